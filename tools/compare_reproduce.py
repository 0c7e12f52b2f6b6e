"""Two `sandframe reproduce --seeds N` tables row by row: A mean -> B mean, Welch p over the seeds,
and each row's sign verdict in A and in B (e.g. 4000 grains against `--grains 8000`, or a table
before and after a change).

    python tools/compare_reproduce.py A/reproduce-seeds.json B/reproduce-seeds.json
"""

import argparse
import json

from scipy import stats


def verdict(row: dict) -> str:
    if not row["resolved"]:
        return "no"
    return "yes " + (">" if row["mean"] > row["reference"] else "<")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("a")
    ap.add_argument("b")
    args = ap.parse_args()
    with open(args.a) as fa, open(args.b) as fb:
        a, b = json.load(fa), json.load(fb)
    same = 0
    for ra, rb in zip(a["rows"], b["rows"], strict=True):
        if ra["trend"] != rb["trend"]:
            raise SystemExit(f"the tables' rows differ: {ra['trend']!r} vs {rb['trend']!r}")
        p = stats.ttest_ind(ra["values"], rb["values"], equal_var=False).pvalue
        flag = "" if verdict(ra) == verdict(rb) else "  VERDICT CHANGED"
        same += not flag
        print(f"{ra['trend'][:76]:76s} {ra['mean']:10.4g} -> {rb['mean']:10.4g}  p {p:.2g}  "
              f"{verdict(ra)} / {verdict(rb)}{flag}")  # fmt: skip
    print(f"{same} of {len(a['rows'])} verdicts the same")


if __name__ == "__main__":
    main()
