"""Rows of one or more studies' member tables against one of them (Welch), as markdown.

    python tools/compare_member_tables.py TABLE_OR_STUDY [...] [--against K] [--metrics a,b]

Each argument is a `members.csv` or a study folder (its `members.csv`, else its
`members/*.json`: a study stopped before it wrote the table). The members are grouped into rows
by their axis columns (those named like ``soil.n_grains``); each row gives every metric's mean
and 95 % CI over its seeds, and its ratio to row K (in the order found; -1 the last) with
Welch's p-value: for rows that are different packings (another grain count), where the same
seed in two rows is not a pair. For tables written at different times (another code, another
default step): say so beside the table - this script only groups and compares.
"""

import argparse
import csv
import json
from pathlib import Path

import numpy as np
from scipy import stats

from master.analysis.stats import t_half_width

METRICS = ("top_peak_displacement_m", "base_reaction_peak_N", "top_peak_acceleration_m_s2",
           "top_rms_acceleration_m_s2", "surface_peak_acceleration_m_s2", "surface_rms_acceleration_m_s2",
           "deposit_packing_fraction", "deposit_coordination_number", "wall_s")  # fmt: skip


def read_members(arg: str) -> list[dict]:
    """The ok members of a members.csv or a study folder, as {column: text}."""
    path = Path(arg)
    table = path if path.suffix == ".csv" else path / "members.csv"
    if table.exists():
        rows = list(csv.DictReader(table.open()))
        if any(r.get("status") == "ok" for r in rows):
            return [r for r in rows if r.get("status") == "ok"]
    out = []
    for f in sorted(path.glob("members/*.json")):
        rec = json.loads(f.read_text())
        if rec.get("status") == "ok":
            row = {k: str(v) for k, v in rec["point"].items()}
            row.update(
                {k: str(v) for k, v in rec["metrics"].items()},
                seed=str(rec["seed"]),
                wall_s=str(rec["wall_s"]),
            )
            out.append(row)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("tables", nargs="+")
    ap.add_argument("--against", type=int, default=-1)
    ap.add_argument("--metrics", default=",".join(METRICS))
    args = ap.parse_args()
    rows: dict[tuple, list[dict]] = {}
    for arg in args.tables:
        for r in read_members(arg):
            key = tuple(sorted((k, r[k]) for k in r if "." in k))
            rows.setdefault(key, []).append(r)
    keys = list(rows)
    ref = keys[args.against]
    metrics = args.metrics.split(",")
    print("| row | seeds | " + " | ".join(metrics) + " |")
    print("|---" * (len(metrics) + 2) + "|")
    for key in keys:
        cells = []
        for m in metrics:
            x = np.array([float(r[m]) for r in rows[key] if r.get(m) not in (None, "", "None")])
            hw = t_half_width(x.std(ddof=1), len(x)) if len(x) > 1 else np.nan
            cell = f"{x.mean():.4g} +- {hw:.2g}"
            y = np.array([float(r[m]) for r in rows[ref] if r.get(m) not in (None, "", "None")])
            if key != ref and len(x) > 1 and len(y) > 1:
                p = stats.ttest_ind(x, y, equal_var=False).pvalue
                cell += f" (x{x.mean() / y.mean():.3f}, p {p:.2g})"
            cells.append(cell)
        name = ", ".join(f"{k}={v}" for k, v in key)
        seeds = ",".join(sorted((r["seed"] for r in rows[key]), key=int))
        print(f"| {name} | {seeds} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
