"""Two `sandframe study` folders of the same scene, metric by metric: are they one population?

python benchmarks/compare_studies.py STUDY_A STUDY_B

For a change that alters round-off (a kernel edit), a study before and after over the same
seeds must agree within sampling noise. Per metric: both means, their relative difference,
Welch's t-test p-value (unpaired: the granular chaos makes the same seed's two runs differ
like two draws once grains lift off) and, paired by seed, the mean difference with its 95 %
CI. A p-value below 0.05 in many metrics would say the change moved the physics.
"""

import json
import sys
from pathlib import Path

import numpy as np
from scipy import stats


def members(folder: Path) -> dict:
    out = {}
    for f in sorted(Path(folder).rglob("members/*.json")):
        rec = json.loads(f.read_text())
        if rec.get("status") == "ok":
            out[(json.dumps(rec["point"], sort_keys=True), rec["seed"])] = rec["metrics"]
    return out


def main():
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
        half = stats.t.ppf(0.975, d.size - 1) * d.std(ddof=1) / np.sqrt(d.size)
        low += p < 0.05
        rel = y.mean() / x.mean() - 1 if x.mean() else float("nan")
        print(f"{name:<40}{x.mean():>13.5g}{y.mean():>13.5g}{rel:>+9.3%}{p:>9.3f}"
              f"{d.mean():>+13.3g} +- {half:<9.2g}")  # fmt: skip
    print(f"{low} of {len(names)} metrics with p < 0.05")


if __name__ == "__main__":
    main()
