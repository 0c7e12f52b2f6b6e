"""The map from micromechanics to the sand users know, from `sandframe study micromechanics`.

python benchmarks/micromechanics_map.py STUDY_DIR [--out docs/micromechanics/map.png]

Rows: bulk packing fraction, coordination, v_p = 4 H f1; columns: contact friction (the sand
settled with its own friction), contact stiffness (k_n and k_s together, as a factor on the
base) and restitution, each varied one at a time from the base row; mean and 95 % CI over the
study's seeds (its stats.json).
"""

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

BASE = {"soil.friction": 0.5, "soil.k_n": 1.2e6, "soil.restitution": 0.5}
AXES = (("soil.friction", "contact friction mu (settled with it too)", 1.0),
        ("soil.k_n", "contact stiffness / base (k_n, k_s together)", 1.2e6),
        ("soil.restitution", "restitution e_n", 1.0))  # fmt: skip
ROWS = (("deposit_packing_fraction", "bulk packing fraction"),
        ("deposit_coordination_number", "coordination"),
        ("v_p_4Hf1_m_s", "v_p = 4 H f1 [m/s]"))  # fmt: skip


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("study")
    ap.add_argument(
        "--out", default=str(Path(__file__).resolve().parents[1] / "docs" / "micromechanics" / "map.png")
    )
    args = ap.parse_args()
    stats = json.loads((Path(args.study) / "stats.json").read_text())
    points = stats["points"]
    fig, axes = plt.subplots(len(ROWS), len(AXES), figsize=(11, 8), sharey="row")
    for c, (axis, label, scale) in enumerate(AXES):
        # the points on this axis: the others at their base values
        on = [p for p in points if all(abs(p["point"][k] - v) < 1e-12 * max(1, abs(v))
                                       for k, v in BASE.items() if k != axis)]  # fmt: skip
        on.sort(key=lambda p: p["point"][axis])
        x = [p["point"][axis] / scale for p in on]
        for r, (metric, ylabel) in enumerate(ROWS):
            ax = axes[r, c]
            m = [p["metrics"].get(metric) or {} for p in on]
            y = [s.get("mean") for s in m]
            err = [s.get("half_width") or 0.0 for s in m]
            keep = [i for i, v in enumerate(y) if v is not None]
            ax.errorbar([x[i] for i in keep], [y[i] for i in keep], yerr=[err[i] for i in keep], fmt="o-",
                        capsize=3)  # fmt: skip
            if c == 0:
                ax.set_ylabel(ylabel)
            if r == len(ROWS) - 1:
                ax.set_xlabel(label)
    fig.suptitle(f"micromechanics -> sand: mean and 95 % CI over {len(stats.get('seeds', []))} packing seeds")
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
