"""``sandframe accuracy SCENE``: what accuracy costs in time, measured.

Each accuracy knob is refined along a ladder, one at a time (the others at the scene's
values), then all together. Every run is the monolithic reference of the scene (the same
physics as the co-simulation without the FMI layer, whose cost is measured separately by
``sandframe bench``). Errors are measured against the finest run of the same ladder, or
against its Richardson extrapolation when the three finest runs show a clean observed order
(0.5 < p < 4); the observed order is reported. Cost: wall time, grain-steps and peak
memory (tracemalloc) of each run.

Knobs: comm_step_s (h), dem_dt_fraction (of the contact period), frame_substep
(Newmark steps per communication step), column_elements (columns only), n_grains (the
same deposit height with smaller grains, the same sand: k_n and k_s scale with the radius
under sphere mass, see :func:`consistent_material`).
"""

import json
import math
import time
import tracemalloc
from pathlib import Path

import numpy as np

from master.analysis.signals import fourier_ratio_at, peak, rms, top_node
from master.analysis.stats import T_INTERVAL, WELCH_INTERVAL, difference_ci, mean_ci
from master.cosim.monolithic import run_monolithic
from master.cosim.scene import Plan
from master.output.plots import plot_accuracy_pareto
from sandframe_common.errors import ConfigError, SimulationError
from soil_fmu.config import Numerics, grain_mean_radius_m

from .executor import map_tasks

QUANTITIES = (
    "top_disp_peak",
    "top_disp_rms",
    "top_acc_peak",
    "top_acc_rms",
    "surface_acc_peak",
    "amplification_at_f",
)


def ladders(plan: Plan) -> dict[str, list]:
    """Each accuracy knob's ladder of values, coarse to fine, around the plan's own."""
    h = plan.step_s
    out = {"comm_step_s": [4 * h, 2 * h, h, h / 2]}
    if plan.soil is not None:
        frac = plan.soil.get("dt_fraction", Numerics().dt_fraction)
        out["dem_dt_fraction"] = [4 * frac, 2 * frac, frac, frac / 2]
        n = int(plan.soil.get("n_grains", 4000))
        out["n_grains"] = [max(n // 4, 50), max(n // 2, 100), n]
    if plan.structure is not None:
        out["frame_substep"] = [1, 2, 4, 8]
        if plan.structure.get("structure_kind") == "column":
            n = int(plan.structure.get("column_elements", 10))
            out["column_elements"] = [max(n // 2, 1), n, 2 * n, 4 * n]
    return out


def variant(plan: Plan, knob: str, value) -> Plan:
    """The plan with one accuracy knob at ``value``: a new plan, validated again."""
    if knob == "comm_step_s":
        return plan.with_changes(step_s=float(value))
    if knob == "dem_dt_fraction":
        return plan.with_changes(soil={**plan.soil, "dt_fraction": float(value)})
    if knob == "n_grains":
        return plan.with_changes(soil={**consistent_material(plan.soil), "n_grains": int(value)})
    if knob == "frame_substep":
        return plan.with_changes(
            structure={**plan.structure, "max_internal_step_s": plan.step_s / int(value) * (1 + 1e-9)}
        )
    if knob == "column_elements":
        return plan.with_changes(structure={**plan.structure, "column_elements": int(value)})
    raise ConfigError(
        f"accuracy knob {knob!r} is not known: expected comm_step_s, dem_dt_fraction, n_grains, "
        "frame_substep or column_elements"
    )


def consistent_material(soil: dict) -> dict:
    """The soil parameters with the scene's sand held fixed under a grain-count refinement:
    k_n and k_s given for the scene's own grain size (``stiffness_reference_radius_m``, unless
    the scene set one), so smaller grains get k x r / r_ref. Under sphere mass a fixed k would
    make smaller grains a stiffer sand (v_p ~ r^-1/2): the ladder would then measure a change of
    material, not of resolution. Disk mass at a fixed thickness needs nothing."""
    if soil.get("mass_model", "sphere") != "sphere" or soil.get("stiffness_reference_radius_m", 0.0):
        return dict(soil)
    r_ref = grain_mean_radius_m(
        int(soil.get("n_grains", 4000)), soil.get("deposit_height_m", 1.9), soil.get("width_m", 1.0)
    )
    return {**soil, "stiffness_reference_radius_m": r_ref}


def quantities(result) -> dict[str, float]:
    """The accuracy quantities of a run: the top node's peak and RMS displacement and
    acceleration, the surface peak and the amplification at the excitation frequency."""
    sig, t = result.signals, result.time_s
    q = {}
    top = top_node(sig)
    if top is not None and f"{top}.displacement" in sig:
        d, a = sig[f"{top}.displacement"], sig[f"{top}.acceleration"]
        q.update(top_disp_peak=peak(d), top_disp_rms=rms(d), top_acc_peak=peak(a), top_acc_rms=rms(a))
    if "surface_acceleration" in sig:
        s, b = sig["surface_acceleration"], sig["bedrock_acceleration"]
        q["surface_acc_peak"] = peak(s)
        q["amplification_at_f"] = fourier_ratio_at(t, s, b, result.plan.bedrock["frequency_hz"])
    return q


def measure(plan: Plan) -> dict:
    # One untimed step first: a new deposit is settled (and cached) and kernels compiled
    # here, so the timed run is the simulation alone.
    """One timed in-process run of a plan: wall time, peak memory, grain-steps and quantities."""
    run_monolithic(plan.with_changes(duration_s=plan.step_s, output_interval_steps=1))
    tracemalloc.start()
    t0 = time.perf_counter()
    res = run_monolithic(plan)
    wall = time.perf_counter() - t0
    _, mem_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    grain_steps = 0
    if plan.soil is not None:
        grain_steps = int(res.info.get("grain_steps", 0))
    return {"wall_s": wall, "peak_mem_mb": mem_peak / 2**20, "grain_steps": grain_steps, "q": quantities(res)}


def richardson_reference(values, runs, name):
    """(reference value, observed order or None) for quantity ``name`` along a ladder
    ordered coarse -> fine with constant refinement ratio."""
    qs = [r["q"].get(name) for r in runs]
    if any(v is None for v in qs):
        return None, None
    if len(qs) >= 3:
        q1, q2, q3 = qs[-3:]
        ratio = abs(values[-2] / values[-1]) if values[-1] else 2.0
        ratio = 1.0 / ratio if ratio < 1 else ratio
        d1, d2 = q1 - q2, q2 - q3
        if d2 != 0 and d1 / d2 > 0:
            p = math.log(abs(d1 / d2)) / math.log(ratio)
            if 0.5 < p < 4:
                # q = q* + C v^p: q3 - q* = (q2 - q3) / (r^p - 1), so q* = q3 - d2 / (r^p - 1).
                return q3 - d2 / (ratio**p - 1.0), p
    return qs[-1], None


def ladder_base(plan: Plan, progress=print) -> Plan:
    """The plan every ladder level runs: its duration a whole number of the coarsest
    communication step (4 h), so that each level covers the same time (said when shortened)."""
    coarse = 4 * plan.step_s
    n = math.floor(plan.duration_s / coarse + 1e-9)
    if n < 1:
        raise ConfigError(
            f"accuracy: run.duration_s = {plan.duration_s} s is shorter than the ladder's coarsest step "
            f"4 h = {coarse:g} s: expected a run of at least {coarse:g} s"
        )
    if abs(n * coarse - plan.duration_s) <= 1e-9 * plan.duration_s:
        return plan
    progress(
        f"accuracy: the run is shortened to {n * coarse:g} s, a whole number of the coarsest "
        f"step {coarse:g} s"
    )
    return plan.with_changes(duration_s=n * coarse)


def study(plan: Plan, progress=print) -> dict:
    """Error against cost of each accuracy knob's ladder on one packing (in-process runs)."""
    plan = ladder_base(plan, progress)
    table = []
    lad = ladders(plan)
    lad["joint"] = [0, 1, 2]
    progress("accuracy: warm-up run (JIT and deposit cache, not timed)")
    run_monolithic(plan)
    for knob, values in lad.items():
        runs = []
        for k, v in enumerate(values):
            if knob == "joint":
                # Level k takes, for every knob, the k-th of its three finest values.
                p = plan
                for kn, vals in ladders(plan).items():
                    p = variant(p, kn, vals[len(vals) - 3 + k])
            else:
                p = variant(plan, knob, v)
            progress(f"accuracy: {knob} = {v} ...")
            runs.append(measure(p))
        for v, r in zip(values, runs, strict=True):
            table.append({"knob": knob, "value": v, **r})
    return score({"scene": plan.name, "table": table, "observed_order": {}})


def score(result: dict) -> dict:
    """Errors and observed orders of every ladder from its runs' quantities (``q``): run after
    a study, or again on a saved accuracy.json (``python -m master.studies.accuracy FILE``)."""
    orders = {}
    knobs = dict.fromkeys(r["knob"] for r in result["table"])
    for knob in knobs:
        runs = [r for r in result["table"] if r["knob"] == knob]
        values = [r["value"] for r in runs]
        for r in runs:
            r["err"] = {}
        for name in QUANTITIES:
            ref, p_obs = richardson_reference(values, runs, name)
            if ref is None:
                continue
            orders.setdefault(knob, {})[name] = p_obs
            for r in runs:
                r["err"][name] = abs(r["q"][name] - ref) / max(abs(ref), 1e-300)
    result["observed_order"] = orders
    return result


def recommend(result: dict, target: float) -> dict:
    """For each knob, the coarsest value of its ladder (ladders run from cheap to costly) whose
    every error is <= ``target`` (relative), the other knobs at the scene's values; None where
    no value meets it. Wall times of runs of equal work differ only by the machine's noise, so
    the ladder order, not the measured time, decides."""
    out = {"target": target, "per_knob": {}}
    knobs = dict.fromkeys(r["knob"] for r in result["table"] if r["knob"] != "joint")
    for knob in knobs:
        ok = [
            r
            for r in result["table"]
            if r["knob"] == knob and r.get("err") and max(r["err"].values()) <= target
        ]
        best = ok[0] if ok else None
        out["per_knob"][knob] = (
            None
            if best is None
            else {"value": best["value"], "wall_s": best["wall_s"], "max_error": max(best["err"].values())}
        )
    return out


def write(result: dict, out_dir: Path, target: float) -> Path:
    """accuracy.json, accuracy.md and pareto.png of a single-packing study into ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    result["recommendation"] = recommend(result, target)
    (out_dir / "accuracy.json").write_text(json.dumps(result, indent=2, default=float))
    names = [q for q in QUANTITIES if any(q in r.get("err", {}) for r in result["table"])]
    lines = [
        "| knob | value | "
        + " | ".join(f"err {n}" for n in names)
        + " | wall [s] | grain-steps | mem [MB] |",
        "|---" * (len(names) + 5) + "|",
    ]
    for r in result["table"]:
        errs = " | ".join(f"{r.get('err', {}).get(n, float('nan')):.2e}" for n in names)
        lines.append(
            f"| {r['knob']} | {r['value']:.4g} | {errs} | {r['wall_s']:.2f} | {r['grain_steps']:.3g} | "
            f"{r['peak_mem_mb']:.1f} |"
        )
    lines.append("")
    lines.append(
        "Observed orders (None: no clean order; error against the finest run): "
        + "; ".join(
            f"{k}: " + ", ".join(f"{q}={'-' if p is None else f'{p:.2f}'}" for q, p in v.items())
            for k, v in result["observed_order"].items()
        )
    )
    rec = result["recommendation"]["per_knob"]
    lines.append("")
    lines.append(
        f"Cheapest value of each knob with every error <= {target:.2%} (others at the scene's values): "
        + "; ".join(
            f"{k}: "
            + (
                "none on this ladder"
                if v is None
                else f"{v['value']:.4g} ({v['wall_s']:.2f} s, max error {v['max_error']:.2%})"
            )
            for k, v in rec.items()
        )
    )
    (out_dir / "accuracy.md").write_text("\n".join(lines) + "\n")
    plot_accuracy_pareto(result, out_dir / "pareto.png")
    return out_dir


if __name__ == "__main__":
    # Re-score a saved study (e.g. after a fix to the extrapolation) without rerunning it.
    import sys

    path = Path(sys.argv[1])
    saved = json.loads(path.read_text())
    target = saved.get("recommendation", {}).get("target", 0.01)
    write(score(saved), path.parent, target)
    print((path.parent / "accuracy.md").read_text())


# --------------------------------------------------------------------------- over packing seeds


def _task(item):
    """One accuracy run on a worker: ("warm", plan) settles and compiles, ("run", plan) measures."""
    kind, plan = item
    if kind == "warm":
        run_monolithic(plan.with_changes(duration_s=plan.step_s, output_interval_steps=1))
        return {"warm": True}
    return measure(plan)


def _seed_plan(plan: Plan, seed: int) -> Plan:
    return plan.with_changes(soil={**plan.soil, "seed": seed})


def _ladder_plans(plan: Plan) -> list[tuple[str, object, Plan]]:
    out = []
    for knob, values in ladders(plan).items():
        out += [(knob, v, variant(plan, knob, v)) for v in values]
    for k in range(3):  # the joint ladder, as in study()
        p = plan
        for kn, vals in ladders(plan).items():
            p = variant(p, kn, vals[len(vals) - 3 + k])
        out.append(("joint", k, p))
    return out


def seeds_study(plan: Plan, seeds: int, progress=print, **where) -> dict:
    """The accuracy ladders on ``seeds`` packing samples, each knob's error set against the
    seed-to-seed spread (``where``: workers / scheduler / serial, master.studies.executor.map_tasks).

    For a knob value v and a quantity q: the error of the ensemble mean, |mean_s q_s(v) -
    mean_s ref_s| / |mean_s ref_s| (ref_s: seed s's finest run of that ladder; a per-seed
    Richardson extrapolation is too noisy to average), reported beside the sampling
    uncertainty of the mean itself (the 95 % CI half-width of mean_s ref_s, relative). The
    verdict pairs by seed where the packing is the same (every knob but the grain count): the
    CI of the per-seed differences q_s(v) - ref_s says whether the level differs from the
    finest ("within sampling noise" when it contains 0). The grain-count ladder changes the
    packing, so its levels are independent samples: Welch's CI of the difference of the
    ensemble means decides there."""
    if plan.soil is None:
        raise ConfigError("accuracy --seeds needs a scene with [soil]: seeds are packing samples")
    plan = ladder_base(plan, progress)
    items, waves, warm_keys = {}, [[], []], {}
    for seed in range(1, seeds + 1):
        for knob, value, p in _ladder_plans(_seed_plan(plan, seed)):
            key = f"{seed}|{knob}|{value}"
            items[key] = ("run", p)
            waves[1].append(key)
            deposit = json.dumps(p.soil, sort_keys=True, default=str)
            if deposit not in warm_keys:  # each deposit settled once, before the runs that use it
                warm_keys[deposit] = f"warm|{len(warm_keys)}"
                items[warm_keys[deposit]] = ("warm", p)
                waves[0].append(warm_keys[deposit])
    results = {}
    done = [0]

    def on_result(key, res):
        if "error" in res:
            raise SimulationError(f"accuracy --seeds: run {key} failed: {res['error']}")
        if key.startswith("warm|"):
            return
        results[key] = res
        done[0] += 1
        progress(f"accuracy --seeds: {done[0]}/{len(waves[1])} runs")

    map_tasks(_task, items, on_result, waves=waves, **where)
    per_seed = {}
    for seed in range(1, seeds + 1):
        table = []
        for knob, value, _ in _ladder_plans(_seed_plan(plan, seed)):
            table.append({"knob": knob, "value": value, **results[f"{seed}|{knob}|{value}"]})
        per_seed[seed] = score({"scene": plan.name, "table": table})
    rows = []
    knobs = dict.fromkeys(r["knob"] for r in per_seed[1]["table"])
    for knob in knobs:
        values = [r["value"] for r in per_seed[1]["table"] if r["knob"] == knob]
        runs = {s: [r for r in per_seed[s]["table"] if r["knob"] == knob] for s in per_seed}
        for name in QUANTITIES:
            if any(name not in r["q"] for rs in runs.values() for r in rs):
                continue
            # Against the finest level of each seed: a per-seed Richardson extrapolation is too
            # noisy to average (one seed's wild order moves the whole ensemble's reference).
            finest = [rs[-1]["q"][name] for rs in runs.values()]
            m_f = mean_ci(finest)
            scale = max(abs(m_f["mean"]), 1e-300)
            sampling = None if m_f["half_width"] is None else m_f["half_width"] / scale
            for i, v in enumerate(values):
                qv = [rs[i]["q"][name] for rs in runs.values()]
                m_v = mean_ci(qv)
                err = abs(m_v["mean"] - m_f["mean"]) / scale
                single = [r[i]["err"].get(name) for r in runs.values()]
                row = {"knob": knob, "value": v, "quantity": name, "ensemble_error": err,
                       "sampling_ci_rel": sampling, "single_sample_errors": single,
                       "mean": m_v["mean"], "ci_half_width": m_v["half_width"]}  # fmt: skip
                if knob == "n_grains":  # another grain count is another packing: unpaired (Welch)
                    d = difference_ci(finest, qv)
                    row["difference_resolved"] = d["resolved"]
                    noise = not d["resolved"]
                else:
                    # The same packing at two settings: each seed's difference from its own
                    # finest run, with its CI over the seeds (a paired difference resolves far
                    # smaller changes than the seed-to-seed spread of the means).
                    pd = mean_ci([a - b for a, b in zip(qv, finest, strict=True)])
                    resolved = pd["ci_low"] is not None and (pd["ci_low"] > 0 or pd["ci_high"] < 0)
                    row["paired_difference"] = {**pd, "resolved": bool(resolved)}
                    noise = not resolved
                row["verdict"] = "within sampling noise" if noise else f"{err:.2e}"
                rows.append(row)
    walls = [r["wall_s"] for s in per_seed.values() for r in s["table"]]
    return {"scene": plan.name, "seeds": seeds, "rows": rows, "per_seed": per_seed,
            "confidence": f"{T_INTERVAL}; grain-count levels: {WELCH_INTERVAL}",
            "total_run_wall_s": float(sum(walls))}  # fmt: skip


def write_seeds(result: dict, out_dir: Path) -> Path:
    """accuracy-seeds.json and .md of a study over packing seeds into ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "accuracy-seeds.json").write_text(json.dumps(result, indent=2, default=float))
    n = result["seeds"]
    lines = [
        f"Each knob's error of the ensemble mean over {n} packing samples against the mean of each "
        "seed's finest run. A level is within sampling noise when the 95 % CI of the per-seed "
        "differences from the seed's own finest run contains zero (paired by seed: the same "
        "packing at two settings); n_grains (another packing per level): when Welch's CI of the "
        "difference of the means contains zero.",
        "",
        "| knob | value | quantities within sampling noise | largest resolved error (quantity) | "
        "median single-sample error |",
        "|---|---|---|---|---|",
    ]
    groups: dict = {}
    for r in result["rows"]:
        groups.setdefault((r["knob"], r["value"]), []).append(r)
    for (knob, value), rs in groups.items():
        noise = [r for r in rs if r["verdict"] == "within sampling noise"]
        resolved = [r for r in rs if r["verdict"] != "within sampling noise"]
        worst = max(resolved, key=lambda r: r["ensemble_error"]) if resolved else None
        singles = [e for r in rs for e in r["single_sample_errors"] if e is not None]
        med = f"{np.median(singles):.2e}" if singles else "-"
        lines.append(
            f"| {knob} | {value:.4g} | {len(noise)} of {len(rs)} | "
            + (f"{worst['ensemble_error']:.2e} ({worst['quantity']})" if worst else "none")
            + f" | {med} |"
        )
    lines.append("")
    sampling = {r["quantity"]: r["sampling_ci_rel"] for r in result["rows"] if r["knob"] != "n_grains"}
    lines.append(
        "Sampling uncertainty of the reference means (95 % CI half-width, relative): "
        + ", ".join(f"{q} {v:.2%}" if v is not None else f"{q} -" for q, v in sampling.items())
    )
    (out_dir / "accuracy-seeds.md").write_text("\n".join(lines) + "\n")
    return out_dir
