"""A study's paired differences as a markdown table: each point against the same seed's member at the
axis's first value, relative to that baseline's ensemble mean, with its 95 % CI and the cost.

    python tools/paired_table.py STUDY_DIR [--out FILE.md]

Reads STUDY_DIR/paired.csv and stats.json (written by ``sandframe study``) and the members' wall
times; "R" marks a difference resolved from 0 (its CI excludes 0). For a step or resolution axis
whose first value is the finest, this is the error of each level against the reference, set
against the sampling noise of the pairing, and what each level costs.
"""

import argparse
import csv
import json
import sys
from pathlib import Path


def table(folder: Path) -> str:
    stats = json.loads((folder / "stats.json").read_text())
    rows = list(csv.DictReader((folder / "paired.csv").open()))
    if not rows:
        return "(no paired differences: the study has no grid axis with seeds)\n"
    axis = rows[0]["axis"]
    means = {json.dumps(p["point"][axis]): p["metrics"] for p in stats["points"]}
    base = rows[0]["baseline"]
    base_key = json.dumps(json.loads(base)) if base[:1] in '[{"' else json.dumps(float(base))
    walls: dict[str, list[float]] = {}
    for f in (folder / "members").glob("*.json"):
        m = json.loads(f.read_text())
        if m.get("status") == "ok":
            walls.setdefault(json.dumps(m["point"][axis]), []).append(
                m["info"].get("stepping_wall_s", m["wall_s"])
            )
    levels = list(dict.fromkeys(r[axis] for r in rows))
    metrics = list(dict.fromkeys(r["metric"] for r in rows if not r["metric"].startswith("deposit_")))
    head = f"| metric | {axis} = {base} (reference): mean +- 95 % CI | " + " | ".join(
        f"{v}: difference [95 % CI]" for v in levels
    )
    out = [head + " |", "|---" * (2 + len(levels)) + "|"]
    for metric in metrics:
        ref = means[base_key][metric]
        scale = abs(ref["mean"]) or 1.0
        cells = [f"{ref['mean']:.5g} +- {ref['half_width']:.2g}"]
        for v in levels:
            r = next(x for x in rows if x["metric"] == metric and x[axis] == v)
            d, lo, hi = (100 * float(r[k]) / scale for k in ("mean_difference", "ci95_low", "ci95_high"))
            cells.append(f"{d:+.2f} % [{lo:+.2f}, {hi:+.2f}]" + (" **R**" if r["resolved"] == "True" else ""))
        out.append(f"| {metric} | " + " | ".join(cells) + " |")
    cost = [f"{sum(walls[base_key]) / len(walls[base_key]):.0f} s"] if base_key in walls else ["?"]
    for v in levels:
        w = walls.get(json.dumps(float(v)), [])
        cost.append(f"{sum(w) / len(w):.0f} s" if w else "?")
    out.append("| mean stepping wall per member | " + " | ".join(cost) + " |")
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study_dir")
    ap.add_argument("--out")
    args = ap.parse_args()
    text = table(Path(args.study_dir))
    if args.out:
        Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    sys.exit(main())
