"""``sandframe study``: ensembles over packing seeds and parameter studies, run on Dask.

A scene's ``[study]`` section turns one scene into many *members*::

    [study]
    seeds = 8                                   # packing samples: soil.seed, soil.seed + 1, ...
    grid = { "structure.storey_crack_depth_ratios" = ["0.2", "0.6"], "bedrock.amplitude" = [2e-4, 4e-4] }
    zip = { "soil.preset" = ["dense", "loose"], "soil.friction" = [0.5, 0.3] }   # taken together

(:mod:`master.studies.members`), run by :mod:`master.studies.executor`.

Output folder (one per scene: the same command again continues it):
    members/<key>.json, members/<key>.npz   a member's outcome and its time series, written
                                             atomically when it finishes (json last)
    members.csv                             a row per member: axes, seed, status, wall, metrics
    stats.csv, stats.json                   per point and metric: n, mean, std, 95 % CI of the
                                             mean (Student t, master.analysis.stats)
    stats-vs-<axis>.png, surface-ensemble.png
"""

import csv
import fcntl
import json
import os
import sys
import time
from pathlib import Path

from master.analysis.stats import T_INTERVAL, mean_ci
from master.output.plots import plot_study
from sandframe_common.atomic import atomic_write
from sandframe_common.errors import ConfigError, SetupError

from .executor import Progress, build_fmus_bytes, execute
from .members import FINISHED, Study, code_version, read_member, read_series, split_job_result, write_member


def study_dir(out: Path, name: str) -> Path:
    """The folder of a scene's study: ``out/<name>-study``."""
    return Path(out) / f"{name}-study"


class StudyBusyError(SetupError):
    """Another driver holds the study folder."""


class StudyLock:
    """One driver per study folder: a second one at the same time is refused, not interleaved."""

    def __init__(self, folder: Path, what: str = "sandframe study"):
        self.path = Path(folder) / ".study.lock"
        self.what = what

    def __enter__(self):
        self.fh = open(self.path, "w")  # noqa: SIM115 - held for the study's life
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.fh.close()
            raise StudyBusyError(
                f"another `{self.what}` is writing to {self.path.parent}: wait for it, or use another --out"
            ) from None
        self.fh.write(str(os.getpid()))
        self.fh.flush()
        return self

    def __exit__(self, *exc):
        self.fh.close()


def run_study(study: Study, out_dir: Path, *, workers=None, scheduler=None, serial=False,
              progress=True, retry_failed=False, plots=True) -> dict:  # fmt: skip
    """Run the study's missing members into ``out_dir`` and write its tables; returns stats."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"--out: {str(out_dir)!r} is a file; expected a folder")
    folder = out_dir / "members"
    folder.mkdir(parents=True, exist_ok=True)
    with StudyLock(out_dir):
        records = {}
        for m in study.members:
            rec = read_member(folder, m.key)
            if rec is not None and (
                rec["status"] == "ok" or (rec["status"] in FINISHED and not retry_failed)
            ):
                records[m.key] = rec
        todo = [m for m in study.members if m.key not in records]
        by_key = {m.key: m for m in study.members}
        jobs = study.jobs(todo)
        n_jobs = len(jobs)
        where = "serially" if serial else (f"on {scheduler}" if scheduler else "on a local Dask cluster")
        if progress is True:
            print(
                f"study {study.name}: {len(study.points)} points x {len(study.seeds)} seeds = "
                f"{len(study.members)} members; {len(records)} finished before, {len(todo)} to run as "
                f"{n_jobs} soil runs {where}",
                file=sys.stderr,
            )
        prog = Progress(len(study.members), len(records), progress)
        interrupted = False

        def on_result(jkey, res):
            res = {**res, "received_unix_s": time.time()}
            written = [
                write_member(folder, by_key[k], r) for k, r in split_job_result(jobs[jkey], res).items()
            ]
            for rec in written:
                records[rec["key"]] = rec
            prog.update(written)

        if jobs:
            needs_soil = any("soil" in j["data"] for j in jobs.values())
            needs_frame = any(j["variants"] for j in jobs.values())
            fmus = build_fmus_bytes(needs_soil, needs_frame)
            try:
                execute(jobs, on_result, workers=workers, scheduler=scheduler, serial=serial, fmus=fmus)
            except KeyboardInterrupt:
                interrupted = True
        stats = write_tables(study, out_dir, records, plots=plots)
        stats["interrupted"] = interrupted
        return stats


def write_tables(study: Study, out_dir: Path, records: dict, plots: bool = True) -> dict:
    """members.csv, stats.csv, stats.json (and plots) over the study's finished members."""
    recs = [records[m.key] for m in study.members if m.key in records]
    metrics = sorted({k for r in recs for k in r.get("metrics", {})})
    rows = []
    for m in study.members:
        r = records.get(m.key, {"status": "pending", "message": "", "metrics": {}, "wall_s": None})
        rows.append(
            {"key": m.key, **{a: m.point.get(a) for a in study.axes}, "seed": m.seed, "status": r["status"],
             "wall_s": r.get("wall_s"), **{k: r["metrics"].get(k) for k in metrics}, "message": r["message"]}
        )  # fmt: skip
    header = ["key", *study.axes, "seed", "status", "wall_s", *metrics, "message"]

    def write_csv(path, header, rows):
        def w(p):
            with open(p, "w", newline="") as fh:
                wr = csv.DictWriter(fh, fieldnames=header)
                wr.writeheader()
                wr.writerows([{k: ("" if v is None else v) for k, v in row.items()} for row in rows])

        atomic_write(path, w)

    write_csv(out_dir / "members.csv", header, rows)
    points = []
    stat_rows = []
    for point in study.points:
        mem = [m for m in study.members if m.point == point]
        ok = [records[m.key] for m in mem if records.get(m.key, {}).get("status") == "ok"]
        per = {k: mean_ci([r["metrics"].get(k) for r in ok]) for k in metrics}
        points.append({"point": point, "members": len(mem), "ok": len(ok), "metrics": per})
        for k, s in per.items():
            stat_rows.append({**point, "metric": k, "n": s["n"], "mean": s["mean"], "std": s["std"],
                              "ci95_low": s["ci_low"], "ci95_high": s["ci_high"]})  # fmt: skip
    write_csv(
        out_dir / "stats.csv", [*study.axes, "metric", "n", "mean", "std", "ci95_low", "ci95_high"], stat_rows
    )
    counts = {
        s: sum(1 for r in rows if r["status"] == s)
        for s in ("ok", "failed", "lost", "interrupted", "pending")
    }
    stats = {
        "study": study.name,
        "axes": study.axes,
        "seeds": study.seeds,
        "members": counts,
        "complete": counts["ok"] == len(rows),
        "confidence": {"level": 0.95, "method": T_INTERVAL},
        # The code the members ran (their keys name it), not the code on disk when the stats are
        # written: an edit during a study relabelled every finished member's numbers.
        "code_version": study.code_version or code_version(),
        "points": points,
        "paired": paired_differences(study, records, metrics),
    }
    paired_rows = [
        {"axis": d["axis"], **d["point"], "baseline": d["baseline"], "metric": metric, "n": s["n"],
         "mean_difference": s["mean"], "ci95_low": s["ci_low"], "ci95_high": s["ci_high"],
         "resolved": s["resolved"]}
        for d in stats["paired"] for metric, s in d["metrics"].items()
    ]  # fmt: skip
    write_csv(
        out_dir / "paired.csv",
        [
            "axis",
            *study.axes,
            "baseline",
            "metric",
            "n",
            "mean_difference",
            "ci95_low",
            "ci95_high",
            "resolved",
        ],
        paired_rows,
    )
    text = json.dumps(stats, indent=2, allow_nan=False, default=str)
    atomic_write(out_dir / "stats.json", lambda p: p.write_text(text))
    if plots and recs:
        plot_study(
            study, out_dir, points, metrics, surface_ensembles(study, out_dir / "members", records, points)
        )
    return stats


def read_members_table(out_dir: Path) -> list[dict]:
    """members.csv read back: one dict a member, numbers as floats (the seed an int), an empty
    cell as None."""

    def cell(key, text):
        if text == "":
            return None
        if key in ("key", "status", "message"):
            return text
        try:
            return int(text) if key == "seed" else float(text)
        except ValueError:
            return text  # a grid value that is a string (e.g. a preset's name)

    with open(Path(out_dir) / "members.csv", newline="") as fh:
        return [{k: cell(k, v) for k, v in row.items()} for row in csv.DictReader(fh)]


def surface_ensembles(study: Study, folder: Path, records: dict, points: list[dict]) -> list:
    """(title, [(time, surface acceleration), ...]) per soil point with ok members, read from
    the members' files: structures share their soil run, so one entry per soil point."""
    out, seen = [], set()
    for p in points:
        soil_point = {k: v for k, v in p["point"].items() if not k.startswith("structure.")}
        tag = json.dumps(soil_point, sort_keys=True, default=str)
        if not p["ok"] or tag in seen:
            continue
        seen.add(tag)
        series = []
        for m in study.members:
            if m.point == p["point"] and records.get(m.key, {}).get("status") == "ok":
                s = read_series(folder, m.key)
                if s is not None and "surface_acceleration" in s:
                    series.append((s["time_s"], s["surface_acceleration"]))
        if series:
            out.append((", ".join(f"{k}={v}" for k, v in soil_point.items()) or "base scene", series))
    return out


def paired_differences(study: Study, records: dict, metrics: list[str]) -> list[dict]:
    """For every axis and every point off its first value: each metric's difference from the
    member of the same seed at the axis's first value (all other axes equal), with its mean
    and 95 % CI over the seeds. The same packing under two settings differs far less than two
    packings, so a paired difference resolves changes an unpaired comparison cannot."""
    ok = {m.key: records[m.key] for m in study.members if records.get(m.key, {}).get("status") == "ok"}
    by_point_seed = {(json.dumps(m.point, sort_keys=True, default=str), m.seed): m for m in study.members}
    out = []
    for axis in study.axes:
        first = study.points[0][axis] if study.points else None
        for point in study.points:
            if point[axis] == first:
                continue
            base_point = json.dumps({**point, axis: first}, sort_keys=True, default=str)
            diffs: dict[str, list] = {k: [] for k in metrics}
            for seed in study.seeds:
                m = by_point_seed.get((json.dumps(point, sort_keys=True, default=str), seed))
                b = by_point_seed.get((base_point, seed))
                if m is None or b is None or m.key not in ok or b.key not in ok:
                    continue
                for k in metrics:
                    x, y = ok[m.key]["metrics"].get(k), ok[b.key]["metrics"].get(k)
                    if x is not None and y is not None:
                        diffs[k].append(x - y)
            stats = {}
            for k, d in diffs.items():
                s = mean_ci(d)
                s["resolved"] = bool(s["ci_low"] is not None and (s["ci_low"] > 0 or s["ci_high"] < 0))
                stats[k] = s
            out.append({"axis": axis, "point": point, "baseline": first, "metrics": stats})
    return out
