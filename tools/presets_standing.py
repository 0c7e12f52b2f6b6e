"""Do the presets stand? The presets_standing study's table: each preparation's density and how far
its surface sank under the small-strain test, over packing seeds.

    sandframe study presets_standing
    python tools/presets_standing.py runs/presets_standing-study [--out DIR]

Per preparation (a preset, or one of the study's settle_friction values, the largest the loosest):
the bulk packing fraction and void ratio, the relative density D_r = (e_max - e) / (e_max - e_min)
with e_min the frictionless preparation's and e_max the one settled with friction 1.0, each of the
same seed (paired), f1 of the vertical column (the white noise's H1; the paper's input is 20 Hz),
and the surface settlement (mean +- the 95 % interval of the mean, and the
largest over the seeds) against the criterion: at most 0.05 % of the deposit's height. Writes
presets_standing.md and .json.
"""

import argparse
import json
import sys
from pathlib import Path

LIMIT = 5e-4  # of the settled height


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study")
    ap.add_argument("--out")
    args = ap.parse_args(argv)
    from master.analysis.stats import mean_ci
    from master.studies.modulus import members_of

    recs = members_of(Path(args.study))
    groups: dict = {}
    for r in recs:
        p = r["point"]
        name = p["soil.preset"] if float(p.get("soil.settle_friction", -1.0)) < 0 else (
            f"settled with friction {float(p['soil.settle_friction']):g}")  # fmt: skip
        groups.setdefault(name, {})[r["seed"]] = r
    # e_max: the preparation settled with the most friction (the study's settle_friction 1.0)
    explicit = {float(n.rsplit(" ", 1)[-1]): g for n, g in groups.items() if n.startswith("settled with")}
    loosest = explicit[max(explicit)] if explicit else {}
    densest = groups.get("dense", {})
    rows = []
    for name, by_seed in groups.items():
        e, dr, settle, ratio, phi, f1 = [], [], [], [], [], []
        for seed, r in by_seed.items():
            m = r["metrics"]
            height = float(r["info"].get("settled_height_m") or 0.0)
            e.append(m.get("deposit_void_ratio"))
            phi.append(m.get("deposit_packing_fraction"))
            f1.append(m.get("f1_hz"))
            s = m.get("surface_settlement_m")
            settle.append(s)
            ratio.append(s / height if s is not None and height else None)
            lo, hi = loosest.get(seed), densest.get(seed)
            if lo and hi:
                e_max, e_min = lo["metrics"]["deposit_void_ratio"], hi["metrics"]["deposit_void_ratio"]
                dr.append((e_max - m["deposit_void_ratio"]) / (e_max - e_min))
        worst = max((x for x in ratio if x is not None), default=None)
        rows.append({
            "preparation": name, "seeds": len(by_seed),
            "settle_friction": by_seed[min(by_seed)]["scene"]["soil"].get("settle_friction", -1.0),
            "packing_fraction": mean_ci(phi), "void_ratio": mean_ci(e), "relative_density": mean_ci(dr),
            "f1_hz": mean_ci(f1),
            "surface_settlement_m": mean_ci(settle), "settlement_over_height": mean_ci(ratio),
            "largest_settlement_over_height": worst, "stands": worst is not None and worst <= LIMIT,
        })  # fmt: skip
    out = Path(args.out or args.study)
    out.mkdir(parents=True, exist_ok=True)
    (out / "presets_standing.json").write_text(
        json.dumps({"limit_over_height": LIMIT, "rows": rows}, indent=1)
    )

    def ci(c, fmt):
        if c["mean"] is None:
            return "n/a"
        return format(c["mean"], fmt) + (
            "" if c["half_width"] is None else " +- " + format(c["half_width"], fmt)
        )

    head = (
        "| preparation | seeds | packing fraction | void ratio | D_r | f1 (vertical) [Hz] | settlement [mm] "
    )
    lines = [
        head + "| settlement / H (largest) | stands (<= 0.05 %) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        mm = {k: (None if v is None else v * 1e3) for k, v in r["surface_settlement_m"].items()
              if k in ("mean", "half_width")}  # fmt: skip
        worst = r["largest_settlement_over_height"]
        lines.append(
            f"| {r['preparation']} | {r['seeds']} | {ci(r['packing_fraction'], '.4f')} | "
            f"{ci(r['void_ratio'], '.4f')} "
            f"| {ci(r['relative_density'], '.2f')} | {ci(r['f1_hz'], '.1f')} | {ci(mm, '.3f')} | "
            f"{'n/a' if worst is None else format(worst, '.3%')} | {'yes' if r['stands'] else 'NO'} |"
        )
    (out / "presets_standing.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
