"""The map from micromechanics to the sand users know, from `sandframe study micromechanics`.

python tools/micromechanics_map.py STUDY_DIR [--out docs/micromechanics/map.png] [--table]

Rows: bulk packing fraction, coordination, v_p = 4 H f1, f1's damping ratio from the ring-down
after the noise (members whose scene stops the noise before the run ends); columns: contact friction (the sand
settled with its own friction), contact stiffness (k_n and k_s together, as a factor on the
base) and restitution, each varied one at a time from the base row; mean and 95 % CI over the
study's seeds (its stats.json).
"""

import argparse
import json
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

BASE = {"soil.friction": 0.5, "soil.k_n": 1.2e6, "soil.restitution": 0.5}
AXES = (("soil.friction", "contact friction mu (settled with it too)", 1.0),
        ("soil.k_n", "contact stiffness / base (k_n, k_s together)", 1.2e6),
        ("soil.restitution", "restitution e_n", 1.0))  # fmt: skip
ROWS = (("deposit_packing_fraction", "bulk packing fraction"),
        ("deposit_coordination_number", "coordination"),
        ("v_p_4Hf1_m_s", "v_p = 4 H f1 [m/s]"),
        ("f1_damping_ratio_free_decay", "f1 damping ratio (ring-down)"))  # fmt: skip


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("study")
    ap.add_argument(
        "--out", default=str(Path(__file__).resolve().parents[1] / "docs" / "micromechanics" / "map.png")
    )
    ap.add_argument("--table", action="store_true", help="print the table of the deposit page too")
    ap.add_argument(
        "--recompute-damping", action="store_true",
        help="read f1's damping from each member's series with this code's free_decay_damping, not "
        "the value its record holds (a study run before the reader changed)",
    )  # fmt: skip
    args = ap.parse_args()
    if args.recompute_damping:
        recompute_damping(Path(args.study))
    if args.table:
        print_table(Path(args.study))
    stats = json.loads((Path(args.study) / "stats.json").read_text())
    points = member_stats(Path(args.study), [p["point"] for p in stats["points"]])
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
    fig.suptitle(f"micromechanics -> sand: mean and 95 % CI over {len(stats.get('seeds', []))} packing seeds "
                 "(f1, v_p, damping: members whose surface did not sink > 1 mm)")  # fmt: skip
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


LABELS = (
    (
        {"soil.friction": 0.5, "soil.k_n": 1.2e6, "soil.restitution": 0.5},
        "base (mu 0.5, k_n 1.2e6 N/m, e_n 0.5)",
    ),
    ({"soil.friction": 0.2}, "friction 0.2"),
    ({"soil.friction": 0.8}, "friction 0.8"),
    ({"soil.k_n": 6e5}, "stiffness x0.5"),
    ({"soil.k_n": 2.4e6}, "stiffness x2"),
    ({"soil.restitution": 0.2}, "restitution 0.2"),
    ({"soil.restitution": 0.8}, "restitution 0.8"),
)
TABLE = (("deposit_packing_fraction", 3), ("deposit_void_ratio", 3), ("deposit_coordination_number", 2),
         ("f1_hz", 2), ("v_p_4Hf1_m_s", 0), ("f1_damping_ratio_free_decay", 4))  # fmt: skip


RECOMPUTED: dict = {}  # member key -> f1's damping read again (--recompute-damping)


def recompute_damping(study: Path) -> None:
    """f1's ring-down damping of every ok member again from its series, with this code's reader
    (master.analysis.column.free_decay_damping), f1 from its record, the rest time from its scene."""
    from master.analysis.column import free_decay_damping
    from master.studies.members import _rest_from

    changed = 0
    for f in sorted((study / "members").glob("*.json")):
        r = json.loads(f.read_text())
        f1, rest = r["metrics"].get("f1_hz"), _rest_from(r.get("scene") or {})
        if r["status"] != "ok" or not f1 or rest is None:
            continue
        z = np.load(study / "members" / f"{r['key']}.npz")
        value = free_decay_damping(z["time_s"], z["surface_acceleration"], f1, rest)["damping_ratio"]
        RECOMPUTED[r["key"]] = value
        changed += value != r["metrics"].get("f1_damping_ratio_free_decay")
    print(f"f1's damping read again from {len(RECOMPUTED)} members' series "
          f"({changed} differ from their records)")  # fmt: skip


def _metric(r: dict, key: str):
    if key == "f1_damping_ratio_free_decay" and r["key"] in RECOMPUTED:
        return RECOMPUTED[r["key"]]
    return r["metrics"].get(key)


def _sunk(study: Path, records) -> set:
    """Keys of the members whose surface sank more than 1 mm towards the base (a compaction)."""
    sunk = set()
    for r in records:
        z = np.load(study / "members" / f"{r['key']}.npz")
        rel = z["bedrock_displacement"] - z["surface_displacement"]
        if rel[-1] - rel[0] > 1e-3:
            sunk.add(r["key"])
    return sunk


def member_stats(study: Path, points) -> list:
    """Per point, each ROWS metric's mean and 95 % CI from the members' records: the deposit's
    state over every member, f1, v_p and damping over those that did not sink (as the table)."""
    from master.analysis.stats import mean_ci

    records = [json.loads(f.read_text()) for f in sorted((study / "members").glob("*.json"))]
    records = [r for r in records if r["status"] == "ok"]
    sunk = _sunk(study, records)
    out = []
    for point in points:
        mine = [r for r in records if all(abs(r["point"][k] - v) < 1e-9 * max(1.0, abs(v))
                                          for k, v in point.items())]  # fmt: skip
        metrics = {}
        for key, _ in ROWS:
            use = [r for r in mine if key.startswith("deposit_") or r["key"] not in sunk]
            metrics[key] = mean_ci([_metric(r, key) for r in use])
        out.append({"point": point, "metrics": metrics})
    return out


def print_table(study: Path) -> None:
    """The deposit page's table from the members' records (see the module docstring)."""
    from master.analysis.stats import mean_ci

    records = [json.loads(f.read_text()) for f in sorted((study / "members").glob("*.json"))]
    cols = ["point", "packing fraction", "void ratio", "coordination", "f1 [Hz]", "v_p = 4 H f1 [m/s]",
            "f1 damping (ring-down)", "sank > 1 mm"]  # fmt: skip
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for where, label in LABELS:
        want = {**BASE, **where}
        mine = [r for r in records if r["status"] == "ok" and all(
            abs(r["point"][k] - v) < 1e-9 * max(1.0, abs(v)) for k, v in want.items())]  # fmt: skip
        sunk = _sunk(study, mine)
        cells = []
        for key, digits in TABLE:
            # f1, v_p, damping only where the small-strain test measured a column, not a compaction
            use = [r for r in mine if key.startswith("deposit_") or r["key"] not in sunk]
            c = mean_ci([_metric(r, key) for r in use])
            if c["mean"] is None:
                cells.append("-")
                continue
            hw = f" +- {c['half_width']:.{digits}f}" if c["half_width"] is not None else ""
            cells.append(f"{c['mean']:.{digits}f}{hw}" + (f" (n={c['n']})" if c["n"] < len(mine) else ""))
        sank = len(sunk)
        print(f"| {label} | " + " | ".join(cells) + f" | {sank} of {len(mine)} |")


if __name__ == "__main__":
    main()
