"""``sandframe bench``: speed, measured side by side in one run.

- DEM throughput in grain-steps per second at 500 / 4 000 / 16 000 / 64 000 grains with 1
  and 2 threads. The 16 000 and 64 000 deposits are the settled 4 000-grain deposit tiled
  4 and 16 times across the periodic width (same packing, same contacts per grain), so no
  hour-long settling is needed to measure them.
- The same scene through the FMUs (fmpy) and monolithic, wall-time ratio.
- LAMMPS (serial, GRANULAR package: pair gran/hooke/history, fix wall/gran, 2D) on the same
  settled deposit with the same step, stiffnesses and friction, when ``lmp`` is installed.
"""

import json
import math
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from sandframe_common.motion import DEFAULT_AMPLITUDE, DEFAULT_FREQUENCY_HZ


def _deposit_4000():
    from soil_fmu.config import Deposit, SoilConfig, apply_preset

    return SoilConfig(deposit=apply_preset(Deposit(), "dense"))


def _system_from(model, tiles: int, threads: int, rows: bool = True):
    """A GrainSystem of the model's settled deposit tiled ``tiles`` times in x, its grains
    numbered row by row across the whole width, as the deposit generator numbers a deposit that
    wide (packing.initial_grains; settling keeps neighbours about a row apart). Numbered tile by
    tile instead, a grain's neighbours across a tile's edge lie a tile apart in memory: 64 000
    grains ran 1.19x slower so (benchmarks/bench_grain_order.py --tiles 16), which is not what a
    64 000-grain deposit of ours costs. ``rows=False``: tile after tile (for that comparison)."""
    from soil_fmu.system import GrainSystem, pair_tables

    s = model.system
    w = s.width
    pos = np.concatenate([s.pos + np.array([k * w, 0.0]) for k in range(tiles)])
    row = np.floor((pos[:, 1] - pos[:, 1].min()) / (2.0 * float(s.radius.max())))
    order = np.lexsort((pos[:, 0], row)) if rows and tiles > 1 else np.arange(len(pos))
    rep = lambda a: np.concatenate([a] * tiles)[order]  # noqa: E731
    g = GrainSystem(
        pos[order],
        rep(s.radius),
        rep(s.mass),
        rep(s.inertia),
        rep(s.mat),
        pair_tables(model.config.deposit.layers),
        w * tiles,
        s.gravity,
        s.skin,
        tangential=s.tangential,
        rolling=s.rolling,
    )
    g.set_threads(threads)
    g.compute_forces(model.dt_s)
    return g


def grain_steps_per_s(system, dt: float, n_steps: int) -> float:
    """DEM throughput of ``system`` over ``n_steps`` steps of ``dt`` (after a warm-up)."""
    from soil_fmu import kernels as K

    system.run(
        20, 0.0, dt, K.MOTION_HARMONIC_DISPLACEMENT, DEFAULT_AMPLITUDE, 2 * math.pi * DEFAULT_FREQUENCY_HZ
    )  # warm
    t0 = time.perf_counter()
    system.run(
        n_steps,
        0.0,
        dt,
        K.MOTION_HARMONIC_DISPLACEMENT,
        DEFAULT_AMPLITUDE,
        2 * math.pi * DEFAULT_FREQUENCY_HZ,
    )
    return system.n * n_steps / (time.perf_counter() - t0)


def dem_scaling(progress=print) -> list[dict]:
    """Grain-steps per second against the grain count (tiled copies of the paper's deposit)."""
    from soil_fmu.config import Deposit, SoilConfig, apply_preset, default_layers
    from soil_fmu.model import SoilModel

    rows = []
    small = SoilConfig(
        deposit=apply_preset(
            Deposit(width_m=0.35, layers=default_layers(n_grains=500, height_m=0.67, width_m=0.35)), "dense"
        )
    )
    m500 = SoilModel(small)
    m4000 = SoilModel(_deposit_4000())
    for n, model, tiles in ((500, m500, 1), (4000, m4000, 1), (16000, m4000, 4), (64000, m4000, 16)):
        steps = max(200, int(4e7 / n / 20))
        # 1 and 2 threads alternated, five times each, each run from the settled state (a run
        # starts the base motion at t = 0); the best of each is kept: the machine is shared,
        # and the slow runs measure its other tenants. The median is kept too.
        rates = {1: [], 2: []}
        for _ in range(5):
            for threads in (1, 2):
                rates[threads].append(
                    grain_steps_per_s(_system_from(model, tiles, threads), model.dt_s, steps)
                )
        for threads in (1, 2):
            rate = max(rates[threads])
            progress(f"bench: {n} grains, {threads} thread(s): {rate:.3g} grain-steps/s")
            rows.append(
                {
                    "grains": n,
                    "threads": threads,
                    "grain_steps_per_s": rate,
                    "median_grain_steps_per_s": float(np.median(rates[threads])),
                    "ns_per_grain_step": 1e9 / rate,
                    "mem_mb": _arrays_mb(_system_from(model, tiles, threads)),
                }
            )
    return rows


def direction_cost(progress=print, steps: int = 100, repeats: int = 5, threads: int = 0) -> dict:
    """What shaking sideways costs: the paper's 4000-grain deposit advanced through the soil
    core (SoilModel.advance, outputs included, 1 ms steps) shaken vertically (the paper's 20 Hz
    displacement, on the plane), horizontally (a 20 Hz acceleration along x, on the rough base)
    and in both at once; alternated ``repeats`` times from the settled state, best of each;
    ``threads`` as the soil's (0: automatic)."""
    from dataclasses import replace

    from soil_fmu.config import Excitation, Numerics
    from soil_fmu.model import SoilModel

    base = replace(_deposit_4000(), numerics=Numerics(threads=threads))
    x = Excitation(kind="acceleration", amplitude=1.0, frequency_hz=DEFAULT_FREQUENCY_HZ)
    configs = {
        "vertical": base,
        "horizontal": replace(base, excitation=Excitation(kind="none"), excitation_x=x),
        "two-component": replace(base, excitation_x=x),
    }
    models = {name: SoilModel(c) for name, c in configs.items()}
    best = dict.fromkeys(models, math.inf)
    for r in range(repeats):
        names = list(models) if r % 2 == 0 else list(models)[::-1]
        for name in names:
            m = models[name]
            m.reset()
            m.advance(0.0, 1e-3)  # warm
            t0 = time.perf_counter()
            for k in range(1, steps + 1):
                m.advance(k * 1e-3, 1e-3)
            best[name] = min(best[name], time.perf_counter() - t0)
    out = {"grains": models["vertical"].n_grains, "steps_of_1_ms": steps, "threads": threads,
           "repeats": repeats, "rows": []}  # fmt: skip
    for name, m in models.items():
        rate = m.n_grains * steps * 1e-3 / m.dt_s / best[name]
        ratio = best[name] / best["vertical"]
        progress(f"bench: {name} shaking, {rate:.3g} grain-steps/s, {ratio:.3f} x the vertical's time")
        out["rows"].append({"shaking": name, "base": m.base_contact, "wall_s": best[name],
                            "grain_steps_per_s": rate, "time_over_vertical": ratio})  # fmt: skip
    return out


def _arrays_mb(sys_) -> float:
    total = 0
    for v in vars(sys_).values():
        if isinstance(v, np.ndarray):
            total += v.nbytes
        elif isinstance(v, tuple):
            total += sum(a.nbytes for a in v if isinstance(a, np.ndarray))
    return total / 2**20


def fmu_overhead(scene="default", duration_s: float | None = None) -> dict:
    """Wall time of a scene co-simulated against monolithic, alternated, best of each."""
    from master.cosim import scene as scenes
    from master.cosim.monolithic import run_monolithic
    from master.cosim.run import run_cosim

    plan = scenes.load(scene)
    if duration_s:
        plan = plan.with_changes(duration_s=duration_s)
    run_monolithic(plan)  # warm: JIT, deposit cache, FMU build
    run_cosim(plan)
    # Alternate the two, three times each, and keep each one's fastest (the machine is shared).
    t_mono, t_co, loop_mono, loop_co = [], [], [], []
    for _ in range(3):
        t0 = time.perf_counter()
        loop_mono.append(run_monolithic(plan).info["loop_s"])
        t_mono.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        loop_co.append(run_cosim(plan).info["loop_s"])
        t_co.append(time.perf_counter() - t0)
    return {
        "scene": plan.name,
        "steps": plan.n_steps,
        "monolithic_s": min(t_mono),
        "cosim_s": min(t_co),
        "ratio": min(t_co) / min(t_mono),
        "stepping_ratio": min(loop_co) / min(loop_mono),
        "fmu_step_overhead_us": (min(loop_co) - min(loop_mono)) / plan.n_steps * 1e6,
    }


LAMMPS_INPUT = """
dimension 2
units si
atom_style sphere
boundary p f p
comm_modify vel yes
read_data {data}
pair_style gran/hooke/history {kn} {kt} {gn} NULL {mu} 1
pair_coeff * *
neighbor {skin} bin
neigh_modify delay 0
fix g all gravity 9.81 vector 0 -1 0
fix w all wall/gran hooke/history {kn} {kt} {gn} NULL {mu} 1 yplane 0.0 NULL
fix i all nve/sphere
fix e all enforce2d
timestep {dt}
thermo 100000
run 20
run {steps}
"""


def lammps_ratio(progress=print) -> dict | None:
    """Serial LAMMPS vs our serial kernel on the settled 4 000-grain deposit, one run each."""
    lmp = shutil.which("lmp") or shutil.which("lmp_serial")
    if lmp is None:
        return None
    from soil_fmu.model import SoilModel

    model = SoilModel(_deposit_4000())
    s = model.system
    n = s.n
    m_eff = 0.5 * float(np.mean(s.mass))
    beta = float(s.beta[0, 0])
    kn, kt = float(s.kn[0, 0]), float(s.ks[0, 0])
    # LAMMPS' damping is m_eff * gamma_n: gamma_n = 2 beta sqrt(kn / m_eff) at the mean mass.
    gn = 2.0 * beta * math.sqrt(kn / m_eff)
    steps = 20000
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "deposit.data"
        ymax = float(s.pos[:, 1].max() + 2 * s.radius.max())
        lines = [
            "sandframe deposit",
            "",
            f"{n} atoms",
            "1 atom types",
            "",
            f"0 {s.width!r} xlo xhi",
            f"0 {ymax!r} ylo yhi",
            "-0.5 0.5 zlo zhi",
            "",
            "Atoms # sphere",
            "",
        ]
        for i in range(n):
            rho = s.mass[i] / (4.0 / 3.0 * math.pi * s.radius[i] ** 3)
            x = s.pos[i, 0] % s.width
            lines.append(f"{i + 1} 1 {2 * s.radius[i]:.17g} {rho:.17g} {x:.17g} {s.pos[i, 1]:.17g} 0.0")
        data.write_text("\n".join(lines) + "\n")
        inp = Path(tmp) / "in.deposit"
        inp.write_text(
            LAMMPS_INPUT.format(
                data=data, kn=kn, kt=kt, gn=gn, mu=float(s.mu[0, 0]), skin=s.skin, dt=model.dt_s, steps=steps
            )
        )
        # Alternate LAMMPS and ours three times and keep each one's best: the machine is shared.
        lammps_rates, ours_rates = [], []
        for _ in range(3):
            proc = subprocess.run(
                [lmp, "-in", str(inp), "-log", "none"],
                capture_output=True,
                text=True,
                cwd=tmp,
                env={**os.environ, "OMP_NUM_THREADS": "1"},
            )
            loops = re.findall(
                r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", proc.stdout
            )
            if proc.returncode != 0 or not loops:
                progress(f"bench: LAMMPS failed: {proc.stdout[-500:]}{proc.stderr[-500:]}")
                return None
            lammps_rates.append(n * steps / float(loops[-1][0]))
            ours_rates.append(grain_steps_per_s(_system_from(model, 1, 1), model.dt_s, steps))
    lammps_rate, ours_rate = max(lammps_rates), max(ours_rates)
    return {
        "grains": n,
        "steps": steps,
        "repeats": 3,
        "lammps_grain_steps_per_s": lammps_rate,
        "ours_serial_grain_steps_per_s": ours_rate,
        "ratio_ours_over_lammps": ours_rate / lammps_rate,
        "lammps": lmp,
    }


def run_all(out_dir: Path, progress=print) -> dict:
    """Every benchmark into ``out_dir`` (bench.json): DEM scaling, FMU overhead, LAMMPS."""
    out = {"dem": dem_scaling(progress)}
    progress("bench: FMU co-simulation vs monolithic (default scene, and the paper's deposit for 0.1 s)")
    out["fmu_vs_monolithic"] = [fmu_overhead(), fmu_overhead("example2_frame_surface", 0.1)]
    progress("bench: shaken vertically, horizontally, both (the paper's deposit)")
    # two threads, as a user's run has them (automatic threads would time the chooser's picks too)
    out["direction"] = direction_cost(progress, threads=2)
    progress("bench: LAMMPS side by side")
    out["lammps"] = lammps_ratio(progress)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "bench.json").write_text(json.dumps(out, indent=2))
    (out_dir / "bench.md").write_text(table(out))
    return out


def table(out) -> str:
    """The benchmark results as a Markdown table."""
    lines = [
        "| grains | threads | grain-steps/s (best of 5) | median of 5 | ns per grain-step (best) "
        "| arrays [MB] |",
        "|---|---|---|---|---|---|",
    ]
    for r in out["dem"]:
        lines.append(
            f"| {r['grains']} | {r['threads']} | {r['grain_steps_per_s']:.3g} | "
            f"{r['median_grain_steps_per_s']:.3g} | {r['ns_per_grain_step']:.1f} | {r['mem_mb']:.1f} |"
        )
    lines.append("")
    for f in out["fmu_vs_monolithic"]:
        lines.append(
            f"FMU co-simulation vs monolithic ({f['scene']}, {f['steps']} steps of 1 ms): "
            f"{f['cosim_s']:.3f} s vs {f['monolithic_s']:.3f} s, ratio {f['ratio']:.3f}; stepping alone "
            f"ratio {f['stepping_ratio']:.4f} ({f['fmu_step_overhead_us']:.0f} us per step); the rest is the "
            "one-off unzip and model-description parse of each FMU"
        )
    d = out.get("direction")
    if d:
        head = (f"Shaking direction ({d['grains']} grains, {d['threads']} threads, {d['steps_of_1_ms']} "
                f"steps of 1 ms through the soil core, best of {d['repeats']} alternated):")  # fmt: skip
        lines += ["", head, "", "| shaking | base | grain-steps/s | time / vertical |", "|---|---|---|---|"]
        for r in d["rows"]:
            rate, ratio = r["grain_steps_per_s"], r["time_over_vertical"]
            lines.append(f"| {r['shaking']} | {r['base']} | {rate:.3g} | {ratio:.3f} |")
        lines.append("")
    lam = out.get("lammps")
    if lam:
        lines.append(
            f"LAMMPS serial on the same {lam['grains']}-grain deposit: {lam['lammps_grain_steps_per_s']:.3g} "
            f"grain-steps/s; ours serial {lam['ours_serial_grain_steps_per_s']:.3g}: ratio "
            f"{lam['ratio_ours_over_lammps']:.2f}"
        )
    else:
        lines.append("LAMMPS: not installed (Debian package lammps), skipped")
    return "\n".join(lines) + "\n"
