"""Modulus reduction and damping against shear strain from a study of cyclic horizontal tests
(the shipped scene ``modulus_reduction``: one member per base amplitude and packing seed), set
beside the curves engineers use for sand.

Each member's intervals (master.analysis.cyclic, via the study's member metrics) give a shear
strain amplitude, a secant shear modulus and a damping ratio at the interval's mean effective
stress. G_max of an interval is its modulus in the same seed's smallest-amplitude member (paired
by seed: one packing, one G_max), so G/G_max of every member is its own column's. The statistics
are over seeds, per amplitude and interval: means, standard deviations, the 95 % interval of the
mean (Student's t).

The curves drawn beside them (pystrata's, the ``crosscheck`` extra): Darendeli (2001) for a
non-plastic sand (PI 0, OCR 1, 1 Hz, 10 cycles) at each interval's mean effective stress, and
the Seed and Idriss (1970) sand range (their mean, upper and lower curves as pystrata publishes
them: G/G_max mean and upper, damping mean and lower).
"""

import json
from pathlib import Path

import numpy as np

from master.analysis.stats import T_INTERVAL, mean_ci
from sandframe_common.atomic import atomic_write
from sandframe_common.errors import ConfigError

AXIS = "bedrock_x.amplitude"


def members_of(study_dir: Path) -> list[dict]:
    """The finished members' records of a study folder."""
    folder = Path(study_dir) / "members"
    if not folder.is_dir():
        raise ConfigError(
            f"{str(study_dir)!r} is not a study folder (no members/): run `sandframe study` first"
        )
    out = []
    for path in sorted(folder.glob("*.json")):
        try:
            rec = json.loads(path.read_text())
        except (OSError, ValueError):
            continue  # a damaged record: the study itself warns of it and runs the member again
        if rec.get("status") == "ok":
            out.append(rec)
    return out


def curves(records: list[dict]) -> dict:
    """Per interval and amplitude: strain, G/G_max, G and damping over seeds (see the module)."""
    by_seed: dict = {}
    for rec in records:
        amp = rec["point"].get(AXIS)
        if amp is None:
            raise ConfigError(
                f"the study's members vary no {AXIS}: expected the modulus_reduction study's grid"
            )
        by_seed.setdefault(rec["seed"], {})[float(amp)] = rec["metrics"]
    names = {k for m in by_seed.values() for met in m.values() for k in met}
    n_intervals = max((int(k[8:].split("_", 1)[0]) for k in names
                       if k.startswith("interval") and k.endswith("_shear_strain")), default=0)  # fmt: skip
    if not n_intervals:
        raise ConfigError(
            "the study's members hold no stress-strain loops (a harmonic [bedrock_x] with probes)"
        )
    amps = sorted({a for m in by_seed.values() for a in m})
    out = {
        "amplitudes_m_s2": amps,
        "seeds": sorted(by_seed),
        "interval_statistic": T_INTERVAL,
        "intervals": [],
    }
    for k in range(1, n_intervals + 1):
        rows = []
        for a in amps:
            vals = {"strain": [], "g_over_gmax": [], "g_pa": [], "damping": [], "stress_pa": []}
            for m in by_seed.values():
                first, here = m.get(amps[0], {}), m.get(a, {})
                g0, g = (
                    first.get(f"interval{k}_secant_shear_modulus_pa"),
                    here.get(f"interval{k}_secant_shear_modulus_pa"),
                )
                if g is None or not g0:
                    continue
                vals["strain"].append(here[f"interval{k}_shear_strain"])
                vals["g_over_gmax"].append(g / g0)
                vals["g_pa"].append(g)
                vals["damping"].append(here[f"interval{k}_damping_ratio"])
                vals["stress_pa"].append(here[f"interval{k}_mean_effective_stress_pa"])
            rows.append({"amplitude_m_s2": a, "n": len(vals["strain"]),
                         **{q: _stats(v) for q, v in vals.items()}})  # fmt: skip
        out["intervals"].append({"interval": k, "rows": rows})
    return out


def _stats(values) -> dict:
    """mean, sd and the half-width of the mean's 95 % interval (master.analysis.stats.mean_ci)."""
    ci = mean_ci(values)
    return {"mean": ci["mean"], "sd": ci["std"], "half_width": ci["half_width"]}


def reference_curves(stress_kpa: list[float], strains=None) -> dict:
    """Darendeli's G/G_max and damping at each mean effective stress [kPa], and the Seed-Idriss
    sand range, on ``strains`` (pystrata's published curves; None where pystrata is missing)."""
    try:
        import pystrata.site as site
    except ImportError:
        return {"note": "pystrata is not installed: pip install 'sandframe[crosscheck]' for the sand curves"}
    strains = np.logspace(-6, -2, 41) if strains is None else np.asarray(strains, dtype=float)
    out = {"strains": strains.tolist(), "darendeli": []}
    for p in stress_kpa:
        d = site.DarendeliSoilType(
            unit_wt=15.0, plas_index=0, ocr=1, stress_mean=float(p), freq=1, num_cycles=10
        )
        out["darendeli"].append({"mean_effective_stress_kpa": float(p),
                                 "g_over_gmax": np.asarray(d.mod_reduc(strains)).tolist(),
                                 "damping": np.asarray(d.damping(strains)).tolist()})  # fmt: skip
    seed_idriss = {}
    for name, param in (
        ("Mean", "mod_reduc"),
        ("Upper", "mod_reduc"),
        ("Mean", "damping"),
        ("Lower", "damping"),
    ):
        curve = site.NonlinearProperty.from_published(f"Seed & Idriss, Sand {name}", param)
        seed_idriss[f"{param}_{name.lower()}"] = np.asarray(curve(strains)).tolist()
    out["seed_idriss_sand"] = seed_idriss
    return out


def table(result: dict) -> str:
    """The curves as a Markdown table: per interval and amplitude, the means over seeds."""
    lines = ["| interval | sigma'_m [kPa] | base a [m/s2] | n | shear strain | G/G_max | G [MPa] | damping |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for iv in result["intervals"]:
        for r in iv["rows"]:
            if not r["n"]:
                continue
            g = r["g_over_gmax"]
            gh = f" +- {g['half_width']:.2f}" if g["half_width"] is not None else ""
            d = r["damping"]
            dh = f" +- {d['half_width']:.3f}" if d["half_width"] is not None else ""
            lines.append(
                f"| {iv['interval']} | {r['stress_pa']['mean'] / 1e3:.2f} | {r['amplitude_m_s2']:g} | "
                f"{r['n']} | "
                f"{r['strain']['mean']:.2e} | {g['mean']:.3f}{gh} | {r['g_pa']['mean'] / 1e6:.1f} | "
                f"{d['mean']:.4f}{dh} |"
            )
    return "\n".join(lines) + "\n"


def write(study_dir: Path, out_dir: Path | None = None) -> dict:
    """modulus.json, modulus.md and modulus.png of a study into ``out_dir`` (default: the study's)."""
    from master.output.plots import plot_modulus_curves

    result = curves(members_of(study_dir))
    stresses = [iv["rows"][0]["stress_pa"]["mean"] / 1e3 for iv in result["intervals"]]
    result["reference"] = reference_curves(stresses)
    out_dir = Path(out_dir or study_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    text = json.dumps(result, indent=1)
    atomic_write(out_dir / "modulus.json", lambda p: p.write_text(text))
    md = table(result)
    atomic_write(out_dir / "modulus.md", lambda p: p.write_text(md))
    plot_modulus_curves(result, out_dir / "modulus.png")
    return result
