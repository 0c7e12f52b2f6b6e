"""Two `sandframe study` folders of the same scene, metric by metric: are they one population?

python tools/compare_studies.py STUDY_A STUDY_B
python tools/compare_studies.py --rows STUDY [--against K] [--out FILE.md]

For a change that alters round-off (a kernel edit), a study before and after over the same
seeds must agree within sampling noise. Per metric: both means, their relative difference,
Welch's t-test p-value (unpaired: the granular chaos makes the same seed's two runs differ
like two draws once grains lift off) and, paired by seed, the mean difference with its 95 %
CI. A p-value below 0.05 in many metrics would say the change moved the physics.

``--rows``: one study, each parameter point (a zip row, a grid point) against its first point
(``--against K``: its K-th, from 0, -1 the last - e.g. the finest level of a refinement),
unpaired (Welch), as a markdown table: for axes whose points are different packings (another
grain count), where the same seed at two points is not a pair. "R" marks a difference whose 95 %
Welch CI excludes zero; the members' mean wall time is the cost.
"""

import json
import sys
from pathlib import Path

import numpy as np
from scipy import stats

from master.analysis.stats import t_half_width


def members(folder: Path) -> dict:
    out = {}
    for f in sorted(Path(folder).rglob("members/*.json")):
        rec = json.loads(f.read_text())
        if rec.get("status") == "ok":
            out[(json.dumps(rec["point"], sort_keys=True), rec["seed"])] = rec["metrics"]
    return out


def rows_table(folder: Path, against: int = 0) -> str:
    """Each point of one study against its ``against``-th point (Welch), as markdown."""
    folder = next(iter(sorted(Path(folder).rglob("stats.json")))).parent
    points = json.loads((folder / "stats.json").read_text())["points"]
    order = [json.dumps(p["point"], sort_keys=True) for p in points]
    by_point: dict[str, list] = {}
    for f in sorted(folder.glob("members/*.json")):
        rec = json.loads(f.read_text())
        if rec.get("status") == "ok":
            by_point.setdefault(json.dumps(rec["point"], sort_keys=True), []).append(rec)
    order = [k for k in order if k in by_point]
    if len(order) < 2:
        sys.exit(f"{folder}: fewer than two points with finished members")
    order.insert(0, order.pop(against))  # the reference first
    ref = by_point[order[0]]
    names = sorted({k for r in ref for k, v in r["metrics"].items() if isinstance(v, (int, float))})

    def values(recs, name):
        v = np.array([r["metrics"].get(name) for r in recs], dtype=float)
        return v[np.isfinite(v)]

    def wall(recs):
        w = [r.get("wall_s") or r.get("timing", {}).get("wall_s") for r in recs]
        w = [x for x in w if isinstance(x, (int, float))]
        return f"{np.mean(w):.0f} s" if w else "-"

    def label(key):
        return ", ".join(f"{k.split('.')[-1]}={v}" for k, v in json.loads(key).items())

    lines = [f"Each point against `{label(order[0])}` ({len(ref)} members, mean wall {wall(ref)}); "
             "ratio of means, Welch p, R: the 95 % CI of the difference excludes 0.", ""]  # fmt: skip
    head = "| metric | " + " | ".join([f"{label(order[0])}"] + [label(k) for k in order[1:]]) + " |"
    lines += [head, "|---" * (len(order) + 1) + "|"]
    for name in names:
        x = values(ref, name)
        if x.size < 2:
            continue
        cells = [f"{x.mean():.4g} +- {t_half_width(x.std(ddof=1), x.size):.2g}"]
        for key in order[1:]:
            y = values(by_point[key], name)
            if y.size < 2:
                cells.append("-")
                continue
            p = stats.ttest_ind(x, y, equal_var=False).pvalue if np.std(x) + np.std(y) > 0 else 1.0
            ratio = y.mean() / x.mean() if x.mean() else float("nan")
            cells.append(f"{y.mean():.4g} (x{ratio:.3f}, p {p:.2g}){' R' if p < 0.05 else ''}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    cost = [f"{len(by_point[k])}, {wall(by_point[k])}" for k in order]
    lines.append("| members, mean wall | " + " | ".join(cost) + " |")
    return "\n".join(lines) + "\n"


def main():
    if sys.argv[1:2] == ["--rows"]:
        against = int(sys.argv[sys.argv.index("--against") + 1]) if "--against" in sys.argv else 0
        out = rows_table(Path(sys.argv[2]), against)
        if "--out" in sys.argv:
            Path(sys.argv[sys.argv.index("--out") + 1]).write_text(out)
        print(out)
        return
    a, b = members(Path(sys.argv[1])), members(Path(sys.argv[2]))
    common = sorted(set(a) & set(b))
    if not common:
        sys.exit("no member in common (same scene, same seeds?)")
    names = sorted({k for key in common for k, v in a[key].items() if v is not None})
    print(f"{len(common)} members in common")
    print(f"{'metric':<40}{'mean A':>13}{'mean B':>13}{'B/A-1':>9}{'Welch p':>9}{'paired diff +- 95%':>24}")
    low = 0
    for name in names:
        x = np.array([a[k].get(name) for k in common], dtype=float)
        y = np.array([b[k].get(name) for k in common], dtype=float)
        ok = np.isfinite(x) & np.isfinite(y)
        x, y = x[ok], y[ok]
        if x.size < 2:
            continue
        p = stats.ttest_ind(x, y, equal_var=False).pvalue if np.std(x) + np.std(y) > 0 else 1.0
        d = y - x
        half = t_half_width(d.std(ddof=1), d.size)
        low += p < 0.05
        rel = y.mean() / x.mean() - 1 if x.mean() else float("nan")
        print(f"{name:<40}{x.mean():>13.5g}{y.mean():>13.5g}{rel:>+9.3%}{p:>9.3f}"
              f"{d.mean():>+13.3g} +- {half:<9.2g}")  # fmt: skip
    print(f"{low} of {len(names)} metrics with p < 0.05")


if __name__ == "__main__":
    main()
