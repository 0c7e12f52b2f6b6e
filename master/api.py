"""sandframe's public Python API (``import sandframe``): what every ``sandframe`` command calls.

A scene is loaded and validated once (:func:`load_scene`), run through the FMUs or the
in-process reference (:func:`run`), and comes back as a :class:`Result`: the time grid, the
signals with their units, ``summary.json``'s dictionary and :meth:`Result.to_dataframe`. A run
folder on disk reads back into the same type (:func:`read_run`). :func:`deposit` identifies a
deposit on a virtual shaking table; :func:`study` runs members over packing seeds and
parameters on Dask and returns their metrics as a table.

``progress`` means one thing everywhere: ``True`` prints a bar (a terminal) or a line every 5 s
(a log) on stderr, ``False`` prints nothing, and a callable ``progress(done, total)`` is called
instead, in simulated seconds for a run and in members for a study. Scene warnings are Python
warnings of category :class:`SandframeWarning` (filter or record them as any other warning).

Example::

    import sandframe
    scene = sandframe.load_scene("example2_frame_surface")
    result = sandframe.run(scene, progress=False)
    df = result.to_dataframe()          # time_s index, one column per signal (SI units)
    result.summary["frequencies_hz"]
"""

from __future__ import annotations

import dataclasses
import json
import signal
import sys
import tempfile
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from master.cosim import checkpoint as checkpoints
from master.cosim import scene as scenes
from master.cosim.interrupt import SIGNALS, interruptible
from master.cosim.scene import Plan
from master.output import folder, rundir
from sandframe_common.atomic import atomic_write
from sandframe_common.errors import ConfigError, SandframeWarning, SetupError, warn

__all__ = [
    "Result",
    "SandframeWarning",
    "StudyResult",
    "accuracy",
    "bench",
    "build_fmus",
    "deposit",
    "export_ssp",
    "fmu_info",
    "identify",
    "load_scene",
    "merge_reproduce",
    "read_run",
    "report",
    "reproduce",
    "resume",
    "run",
    "shipped_scenes",
    "study",
]

Progress = bool | Callable[[float, float], None]
SceneLike = str | Path | Mapping | Plan | None


def _check_progress(progress) -> None:
    if not (isinstance(progress, bool) or callable(progress)):
        raise ConfigError(
            f"progress = {progress!r} is not allowed: expected True (stderr), False (silent) or a "
            "callable progress(done, total)"
        )


# -- scenes ---------------------------------------------------------------------------------


def load_scene(
    scene: SceneLike = None, *, name: str | None = None, base_dir: str | Path | None = None
) -> Plan:
    """A validated scene, ready to run.

    Parameters
    ----------
    scene : str, Path, dict or Plan, optional
        A scene file (``.toml``), the name of a shipped scene (``sandframe scenes`` lists them;
        ``None`` is ``"default"``), or the scene's tables as a dictionary (the same keys as the
        TOML file: ``{"run": {...}, "bedrock": {...}, "soil": {...}, "structure": {...}}``). A
        plan already loaded is returned as it is.
    name : str, optional
        The scene's name for a dictionary (run folders are named after it); default ``"scene"``.
    base_dir : str or Path, optional
        Where a dictionary's relative paths (``bedrock.record_file``, ``run.start_from``) point;
        default the current folder.

    Returns
    -------
    Plan
        Frozen: change it with ``plan.with_changes(...)``, which validates again.

    Raises
    ------
    ConfigError
        An unknown key, a wrong type or a value out of range, naming the key path, the value and
        what is allowed. Nothing is built or run before the whole scene passes.

    Warns
    -----
    SandframeWarning
        For what runs but may not be what was meant (an input above the Nyquist frequency, ...).
    """
    if isinstance(scene, Plan):
        return scene
    if not (scene is None or isinstance(scene, str | Path | Mapping)):
        raise ConfigError(
            f"scene = {scene!r:.80} is not allowed: expected a scene file, a shipped scene's name, a dict "
            "of the scene's tables or a loaded scene"
        )
    if isinstance(scene, Mapping):
        data = plain_scene(scene)
        base = Path(base_dir) if base_dir is not None else Path.cwd()
        plan = scenes.plan_from_dict(data, name=name or "scene", base_dir=base)
        plan = dataclasses.replace(plan, source_text=tomli_w.dumps(data), source_dir=str(base.resolve()))
    else:
        plan = scenes.load(scene)
    for w in plan.warnings:
        warn(w)
    return plan


def plain_scene(scene: Mapping) -> dict:
    """A deep copy of a scene given as a dict, as TOML holds it: numpy numbers become Python's,
    a value TOML cannot hold is refused naming its key path."""

    def plain(value, path):
        if isinstance(value, Mapping):
            return {str(k): plain(v, f"{path}.{k}" if path else str(k)) for k, v in value.items()}
        if isinstance(value, list | tuple | np.ndarray):
            return [plain(v, f"{path}[{i}]") for i, v in enumerate(list(value))]
        if isinstance(value, np.generic):
            return value.item()
        if value is None or isinstance(value, bool | int | float | str):
            return value
        raise ConfigError(
            f"{path} = {value!r:.60} is not allowed: expected a number, a string, a boolean, a list or a "
            "table"
        )

    return plain(scene, "")


# -- results --------------------------------------------------------------------------------


@dataclass
class Result:
    """A run's output: what :func:`run` returns and :func:`read_run` reads back.

    Attributes
    ----------
    time_s : ndarray, shape (n,)
        The recorded communication times [s].
    signals : dict[str, ndarray]
        Each recorded signal, shape (n,), in SI units (:attr:`units`).
    units : dict[str, str]
        The unit of each signal (``"m/s2"``, ``"m"``, ``"N"``, ...).
    summary : dict
        What ``summary.json`` holds: completeness, peaks, RMS, natural frequencies, the DEM
        step, the measured deposit, site response, the steady window.
    run_dir : Path or None
        The run folder it was written to (or read from); None for a run kept in memory.
    """

    time_s: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    summary: dict
    run_dir: Path | None = None
    interrupted: bool = False
    _plan: Plan | None = field(default=None, repr=False)

    @property
    def complete(self) -> bool:
        """True if the run reached its end with finite signals."""
        return bool(self.summary.get("complete"))

    @property
    def message(self) -> str:
        """Why an incomplete run stopped ('' for a complete one)."""
        return self.summary.get("message", "")

    def to_dataframe(self):
        """The signals as a pandas DataFrame: index ``time_s``, one column per signal, named
        ``"<signal> [<unit>]"``. Needs pandas (``pip install pandas``)."""
        try:
            import pandas as pd  # optional: only this method needs it
        except ImportError:
            raise SetupError("Result.to_dataframe needs pandas: pip install pandas") from None
        cols = {f"{s} [{self.units.get(s, '')}]": v for s, v in self.signals.items()}
        return pd.DataFrame(cols, index=pd.Index(self.time_s, name="time_s"))

    def __repr__(self) -> str:
        state = "complete" if self.complete else f"incomplete: {self.message}"
        where = f", run_dir={str(self.run_dir)!r}" if self.run_dir else ""
        return (
            f"Result({self.summary.get('scene')!r}, {self.time_s.size} samples to "
            f"{self.summary.get('duration_s')} s, {len(self.signals)} signals, {state}{where})"
        )


def _result(res, summ: dict, run_dir: Path | None) -> Result:
    from master.analysis.signals import unit_of

    return Result(
        time_s=res.time_s,
        signals=dict(res.signals),
        units={s: unit_of(s) for s in res.signals},
        summary=summ,
        run_dir=run_dir,
        interrupted=bool(res.interrupted),
        _plan=res.plan,
    )


def read_run(run_dir: str | Path) -> Result:
    """A finished run folder (``sandframe run`` or :func:`run` with ``out``) read back.

    Raises ConfigError naming the folder when a file is missing or damaged, or when
    ``results.csv`` does not reach the end ``summary.json`` records."""
    from master.analysis.signals import unit_of

    run_dir = Path(run_dir)
    t_s, signals, summ = rundir.read_run(run_dir)
    return Result(t_s, signals, {s: unit_of(s) for s in signals}, summ, run_dir=run_dir)


# -- runs -----------------------------------------------------------------------------------


def run(
    scene: SceneLike = None,
    *,
    monolithic: bool = False,
    progress: Progress = False,
    out: str | Path | None = None,
    plots: bool = True,
    checkpoint_every_s: float | None = None,
    keep_checkpoints: int = checkpoints.KEEP,
) -> Result:
    """Run a scene: the soil and frame FMUs through fmpy, or the same physics in-process.

    Parameters
    ----------
    scene : str, Path, dict or Plan, optional
        Anything :func:`load_scene` takes (default: the shipped ``default`` scene).
    monolithic : bool
        Run the physics cores in this process without FMI (the co-simulation's reference).
    progress : bool or callable
        ``True``: a bar with ETA on stderr; a callable ``progress(t_s, duration_s)``: called
        instead; ``False``: silent.
    out : str or Path, optional
        A folder under which a fresh run folder ``<scene>-<time>`` is made and written:
        ``scene.toml``, ``results.csv`` (units in the header), ``summary.json`` and the plots.
        None keeps the result in memory only.
    plots : bool
        Write the PNG plots into the run folder (with ``out``).
    checkpoint_every_s : float, optional
        Write the FMUs' states every so many simulated seconds (a whole number of communication
        steps; needs ``out`` and the co-simulation), so that :func:`resume` can continue the run.
    keep_checkpoints : int
        How many of the newest checkpoints to keep (0: all).

    Returns
    -------
    Result
        Complete, or marked incomplete with the reason (an FMU that stopped, a non-finite
        signal, Ctrl-C or SIGTERM: ``result.interrupted``) and what was computed until then.
    """
    _check_progress(progress)
    plan = load_scene(scene)
    every = None
    if checkpoint_every_s is not None:
        if monolithic:
            raise ConfigError("checkpoints need the co-simulation (the FMUs' states): drop monolithic")
        if out is None:
            raise ConfigError("checkpoints are written into the run folder: give out")
        if isinstance(checkpoint_every_s, bool) or not isinstance(checkpoint_every_s, int | float):
            raise ConfigError(f"checkpoint_every_s = {checkpoint_every_s!r} is not allowed: expected seconds")
        every = round(checkpoint_every_s / plan.step_s)
        if not (every >= 1 and abs(every * plan.step_s - checkpoint_every_s) <= 1e-9 * checkpoint_every_s):
            raise ConfigError(
                f"checkpoint_every_s = {checkpoint_every_s} is not allowed: expected a positive whole "
                f"number of run.step_s = {plan.step_s} s"
            )
    if not isinstance(keep_checkpoints, int) or keep_checkpoints < 0:
        raise ConfigError(f"keep_checkpoints = {keep_checkpoints!r} is not allowed: expected an integer >= 0")
    run_dir = None
    if out is not None:
        run_dir = folder.new_run_dir(Path(out), plan.name)  # before the work: a bad out fails now
        folder.write_scene(run_dir, plan, checkpoint_every_steps=every, keep_checkpoints=keep_checkpoints)
    checkpoint = (every, run_dir, keep_checkpoints) if every is not None else None
    return _execute(plan, run_dir, monolithic, progress, plots, checkpoint=checkpoint)


def resume(run_dir: str | Path, *, progress: Progress = False, plots: bool = True) -> Result:
    """Continue a run stopped after a checkpoint (killed, Ctrl-C, SIGTERM, a crash) from its
    newest intact checkpoint; the result equals an uninterrupted run's. Refused when the run
    folder's ``scene.toml`` was edited since the run started."""
    _check_progress(progress)
    run_dir = Path(run_dir)
    data, info = folder.read_scene_for_resume(run_dir)
    plan = scenes.plan_from_dict(data, name=info["name"], base_dir=Path(info["scene_dir"]))
    every, keep = info["checkpoint_every_steps"], int(info.get("keep_checkpoints", checkpoints.KEEP))
    for w in plan.warnings:
        warn(w)
    refused = []
    while True:  # the newest checkpoint whose files and FMU states can be used, saying which not
        state = checkpoints.read(run_dir, skip=refused)
        try:
            return _execute(plan, run_dir, False, progress, plots, checkpoint=(every, run_dir, keep),
                            resume=state)  # fmt: skip
        except checkpoints.StateRefused as err:
            warn(f"{err}; falling back to the checkpoint before it")
            refused.append(err.path)


def _execute(plan: Plan, run_dir, monolithic, progress, plots, checkpoint=None, resume=None) -> Result:
    from master.cosim.monolithic import run_monolithic
    from master.cosim.run import run_cosim

    try:
        with interruptible():
            if monolithic:
                res = run_monolithic(plan, progress)
            else:
                res = run_cosim(plan, progress, checkpoint=checkpoint, resume=resume)
    except BaseException:
        if run_dir is not None and not any(run_dir.iterdir()):
            run_dir.rmdir()
        raise
    if run_dir is None:
        return _result(res, rundir.summary(res), None)
    # the results are written whole: neither Ctrl-C nor SIGTERM stops the writing half-way
    previous = {s: signal.signal(s, signal.SIG_IGN) for s in SIGNALS}
    try:
        rundir.write_run(res, run_dir, plots=plots)
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    return _result(res, json.loads((run_dir / "summary.json").read_text()), run_dir)


# -- the deposit ----------------------------------------------------------------------------


def deposit(
    scene: SceneLike = None,
    *,
    out: str | Path | None = None,
    progress: bool = False,
    **options,
) -> dict:
    """A scene's deposit on a virtual shaking table: its vertical resonances f1.., f1's damping
    (half-power and ring-down), v_p from f1 and from a pulse's time of flight, the constrained
    modulus M = rho v_p^2, beside the measured density and coordination; with
    ``direction='x'`` the same shaken horizontally (SH waves: v_s and G = rho v_s^2), with v_s
    a third way, from a static test (gravity tilted by a small angle), and the three compared.

    Parameters
    ----------
    scene : str, Path, dict or Plan, optional
        A scene with ``[soil]``.
    out : str or Path, optional
        A folder for ``deposit.json`` and ``deposit.png``; None: a temporary folder, removed after.
    progress : bool
        Progress of the shaking-table runs on stderr.
    **options
        The test's settings, each with its default in ``sandframe deposit --help``:
        ``duration_s``, ``rms_m_s2``, ``band`` (low, high) [Hz], ``resolution_hz``, ``seed``,
        ``ring_down_s``, ``direction`` ('y' or 'x').

    Returns
    -------
    dict
        What ``deposit.json`` holds.
    """
    from master.studies.deposit import DEFAULTS, identify_deposit

    plan = _deposit_scene(scene, options.get("duration_s", DEFAULTS["duration_s"]),
                          options.get("ring_down_s", DEFAULTS["ring_down_s"]))  # fmt: skip
    allowed = {"duration_s", "rms_m_s2", "band", "resolution_hz", "seed", "ring_down_s", "direction"}
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise ConfigError(f"deposit: {unknown[0]!r} is not an option; allowed: {', '.join(sorted(allowed))}")
    band = options.get("band")
    if band is not None and not (len(band) == 2 and band[0] < band[1]):
        raise ConfigError(f"band = {band!r} is not allowed: expected (low_hz, high_hz) with low < high")
    if out is not None:
        return identify_deposit(plan, Path(out), progress=progress, **options)
    with tempfile.TemporaryDirectory(prefix="sandframe-deposit-") as tmp:
        return identify_deposit(plan, Path(tmp), progress=progress, **options)


def _tables(scene, default_name: str) -> tuple[dict, str, Path]:
    """(the scene's tables, its name, the folder its relative paths are taken from), not yet
    validated: from a dict (named ``default_name``, paths from the current folder) or a file."""
    if isinstance(scene, Mapping):
        return plain_scene(scene), default_name, Path.cwd()
    data, path, _ = scenes.read_tables(scene)
    return data, path.stem, path.parent


def _deposit_scene(scene: SceneLike, duration_s, ring_down_s) -> Plan:
    """The scene a deposit test runs on: its [soil] and step, checked (the work estimated) for
    the test's own duration, not for the scene's [run] (a 2 s test of a scene whose own run is
    100 s is not that run)."""
    if isinstance(scene, Plan):
        return scene
    data, name, base = _tables(scene, "scene")
    if "soil" not in data:
        raise ConfigError(f"deposit: scene {name!r} has no [soil]: nothing to identify")
    run = {k: v for k, v in (data.get("run") or {}).items() if k in ("step_s", "max_grain_steps")}
    if isinstance(duration_s, int | float) and isinstance(ring_down_s, int | float) and duration_s > 0:
        run["duration_s"] = float(duration_s) + max(float(ring_down_s), 0.0)
    return load_scene({"run": run, "soil": data["soil"]}, name=name, base_dir=base)


# -- studies --------------------------------------------------------------------------------


@dataclass
class StudyResult:
    """A study's members and statistics: what :func:`study` returns.

    Attributes
    ----------
    members : list[dict]
        One row per member: its key, the grid point's values, the seed, status, wall time [s]
        and each metric (None where a member did not finish) - ``members.csv``'s rows.
    stats : dict
        What ``stats.json`` holds: per grid point each metric's mean with its 95 % CI, counts,
        the paired differences, the code version.
    out_dir : Path or None
        The study folder (None when it ran in a temporary one).
    """

    members: list[dict]
    stats: dict
    out_dir: Path | None = None

    @property
    def complete(self) -> bool:
        """True if every member finished ok."""
        return bool(self.stats.get("complete"))

    def to_dataframe(self):
        """The members as a pandas DataFrame, one row each. Needs pandas."""
        try:
            import pandas as pd  # optional: only this method needs it
        except ImportError:
            raise SetupError("StudyResult.to_dataframe needs pandas: pip install pandas") from None
        return pd.DataFrame(self.members)


def study(
    scene: str | Path | Mapping,
    *,
    seeds: int | None = None,
    grid: Mapping | None = None,
    client=None,
    workers: int | None = None,
    serial: bool = False,
    out: str | Path | None = None,
    progress: Progress = False,
    retry_failed: bool = False,
    plots: bool = True,
) -> StudyResult:
    """Members over packing seeds and parameters, on Dask: one deposit is one sample.

    Parameters
    ----------
    scene : str, Path or dict
        A scene; its ``[study]`` table (``seeds``, ``grid``, ``zip``) is the default design.
    seeds : int, optional
        Packing seeds per grid point (``soil.seed``, ``soil.seed + 1``, ...), replacing
        ``study.seeds``.
    grid : dict, optional
        ``{"section.key": [values, ...]}``, replacing ``study.grid``: every combination runs.
    client : distributed.Client, optional
        Run on this Dask cluster. Default: a local cluster of ``workers`` one-thread processes.
    workers : int, optional
        Workers of the local cluster (default: the cores).
    serial : bool
        Run in this process, one member after another (no Dask).
    out : str or Path, optional
        The study folder: finished members are kept there, so the same call continues a study
        that stopped. None: a temporary folder, removed after.
    progress : bool or callable
        ``True``: progress on stderr; a callable ``progress(members_done, members_total)``.

    Returns
    -------
    StudyResult
    """
    from master.studies.members import parse_study
    from master.studies.study import read_members_table, run_study

    _check_progress(progress)
    data, name, base = _tables(scene, "study")
    if seeds is not None or grid is not None:
        spec = dict(data.get("study", {}))
        if seeds is not None:
            spec["seeds"] = seeds
        if grid is not None:
            spec["grid"] = dict(grid)
        data["study"] = spec
    on = _where(workers, client, serial)
    plan = parse_study(data, name=name, base_dir=base)

    def go(where: Path) -> StudyResult:
        stats = run_study(plan, where, **on, progress=progress, retry_failed=retry_failed, plots=plots)
        points = {m.key: m.point for m in plan.members}  # the grid's values as given, not as CSV text
        rows = [{**row, **points.get(row["key"], {})} for row in read_members_table(where)]
        return StudyResult(rows, stats, where if out is not None else None)

    if out is not None:
        from master.studies.study import study_dir

        return go(study_dir(Path(out), plan.name))
    with tempfile.TemporaryDirectory(prefix="sandframe-study-") as tmp:
        return go(Path(tmp))


# -- the paper's examples, accuracy, identification, site response ----------------------------


def _say(progress) -> Callable[[str], None]:
    """A message sink for the tools that report in lines (accuracy, bench): stderr or nothing."""
    return (lambda m: print(m, file=sys.stderr)) if progress is True else (lambda m: None)


def _where(workers, client, serial) -> dict:
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ConfigError(f"workers = {workers!r} is not allowed: expected an integer >= 1")
    if sum(bool(x) for x in (serial, client is not None, workers)) > 1:
        raise ConfigError("serial, client and workers exclude each other: pick one")
    scheduler = None
    if client is not None:
        scheduler = client if isinstance(client, str) else client.scheduler.address
    return {"workers": workers, "scheduler": scheduler, "serial": serial}


def _check_seeds(seeds) -> None:
    if isinstance(seeds, bool) or not isinstance(seeds, int) or not 2 <= seeds <= 1000:
        raise ConfigError(f"seeds = {seeds!r} is not allowed: expected 2 <= seeds <= 1000 (a CI needs two)")


def reproduce(
    out: str | Path = folder.RUNS / "reproduce",
    *,
    seeds: int | None = None,
    first_seed: int = 1,
    quick: bool = False,
    duration_s: float | None = None,
    steady_from_s: float | None = None,
    grains: int | None = None,
    ramp_cycles: int = 0,
    direction: str = "vertical",
    workers: int | None = None,
    client=None,
    serial: bool = False,
    progress: Progress = False,
) -> dict:
    """The paper's examples as a table against its reported trends.

    ``direction = 'horizontal'``: the same structures on the same sand shaken sideways (the
    frame sways, the column bends; 0.02 g at 20 Hz, master.studies.reproduce.horizontal), over
    ``seeds`` (default 1) packing seeds, written to ``out/reproduce-horizontal.md`` and ``.json``
    beside the vertical table of the same folder; the returned dict carries its ``markdown``.

    Without ``seeds``: one run per sand preset (and one on bedrock), written to
    ``out/reproduce.md``, ``reproduce.json`` and figures; returns the rows. With ``seeds = N``:
    each preset on N packing samples (``first_seed`` ..), every row's mean and 95 % CI over the
    seeds and whether its sign is resolved, written to ``out/reproduce-seeds.md`` and ``.json``;
    finished runs are kept in ``out/runs`` so the same call goes on after an interruption.
    ``grains`` runs the same column of the same sand in that many grains.
    """
    from master.studies import reproduce as rp

    _check_progress(progress)
    if direction not in ("vertical", "horizontal"):
        raise ConfigError(
            f"reproduce: direction = {direction!r} is not allowed: expected 'vertical' or 'horizontal'"
        )
    if direction == "horizontal":
        if ramp_cycles or steady_from_s is not None:
            raise ConfigError("reproduce: ramp_cycles and steady_from_s are for the vertical table (the "
                              "horizontal input has its own 2-cycle ramp)")  # fmt: skip
        if seeds is not None:
            _check_seeds(seeds)
        return rp.reproduce_horizontal(Path(out), seeds or 1, quick=quick, duration_s=duration_s,
                                       progress=progress, n_grains=grains, first_seed=first_seed,
                                       **_where(workers, client, serial))  # fmt: skip
    if first_seed != 1 and seeds is None:
        raise ConfigError("reproduce: first_seed is for seeds = N (the seeds FIRST .. FIRST + N - 1)")
    if seeds is None:
        return rp.reproduce(Path(out), quick=quick, progress=progress, duration_s=duration_s,
                            ramp_cycles=ramp_cycles, steady_from_s=steady_from_s,
                            n_grains=grains)  # fmt: skip
    _check_seeds(seeds)
    if ramp_cycles:
        raise ConfigError("reproduce: ramp_cycles is for the single run; seeds runs the paper's start")
    return rp.reproduce_seeds(Path(out), seeds, quick=quick, duration_s=duration_s, progress=progress,
                              steady_from_s=steady_from_s, n_grains=grains, first_seed=first_seed,
                              **_where(workers, client, serial))  # fmt: skip


def merge_reproduce(parts: list[str | Path], out: str | Path) -> dict:
    """Join seeded reproduce tables of the same runs over disjoint seeds into one (each row's
    mean, CI and verdict recomputed from the joined per-seed values), written to ``out``."""
    from master.studies import reproduce as rp

    table = rp.merge_seed_tables([rp.read_seed_table(Path(d)) for d in parts])
    rp.write_seed_table(table, Path(out))
    return table


def reproduce_markdown(table: dict) -> str:
    """The Markdown of a table :func:`reproduce` or :func:`merge_reproduce` returned."""
    from master.studies import reproduce as rp

    if table.get("direction") == "horizontal":
        return table["markdown"] if "markdown" in table else rp.table_x(table, None)
    return rp.seeds_table(table) if "seed_list" in table or "seeds" in table else rp.table(table)


def accuracy(
    scene: SceneLike,
    *,
    out: str | Path = folder.RUNS,
    seeds: int | None = None,
    duration_s: float | None = None,
    target: float = 0.01,
    workers: int | None = None,
    client=None,
    serial: bool = False,
    progress: bool = False,
) -> Path:
    """Error against cost over a ladder of each accuracy knob (communication step, DEM step,
    grain count, the frame's sub-steps): on one packing, or with ``seeds`` on that many packing
    samples, each level judged against the sampling noise paired by seed. Writes
    ``out/accuracy-<scene>/`` (accuracy.md and .json, pareto.png; or accuracy-seeds.*) and
    returns that folder. ``target``: the relative error the recommendation aims at."""
    from master.studies import accuracy as acc

    plan = load_scene(scene)
    if duration_s:
        plan = plan.with_changes(duration_s=duration_s)
    where = Path(out) / f"accuracy-{plan.name}"
    if seeds is not None:
        _check_seeds(seeds)
        result = acc.seeds_study(plan, seeds, progress=_say(progress), **_where(workers, client, serial))
        return acc.write_seeds(result, where)
    return acc.write(acc.study(plan, progress=_say(progress)), where, target)


def bench(out: str | Path = folder.RUNS / "bench", *, progress: bool = False) -> dict:
    """DEM grain-steps per second (500 to 64 000 grains, one and two threads), the FMU layer
    against the monolithic run, and LAMMPS on the same deposit where installed; writes
    ``out/bench.md`` and ``bench.json`` and returns what they hold."""
    from master.studies.bench import run_all

    return run_all(Path(out), progress=_say(progress))


def bench_markdown(result: dict) -> str:
    """The Markdown table of a :func:`bench` result."""
    from master.studies.bench import table

    return table(result)


def report(
    run_dir: str | Path, *, damping: float = 0.05, smoothing_b: float | None = None
) -> tuple[dict, list]:
    """A finished run's site response computed again from its files (transfer function with
    coherence, response spectra at ``damping``, Arias intensity, the depth profile), written
    into its summary.json and plots; returns (site_response, the PNG paths)."""
    analysis = {"damping": damping} | ({"smoothing_b": smoothing_b} if smoothing_b else {})
    return rundir.recompute_site_response(Path(run_dir), analysis)


def identify(
    *,
    frequencies: list[float] | None = None,
    run: str | Path | None = None,
    scene: SceneLike = None,
    modes: int = 2,
    output_only: bool = False,
    excitation_hz: float | None = None,
    nperseg: int | None = None,
    noise: float = 0.01,
    uniform: bool = False,
    bootstrap: int = 0,
    true: list[float] | None = None,
    out: str | Path | None = None,
    direction: str = "vertical",
    crack_position: float | None = None,
) -> dict:
    """Storey crack depth ratios a/h back from natural frequencies, on the frame model.

    ``direction = 'horizontal'``: from sway frequencies (given, or the run's floors'
    ``acceleration_x``): the storeys' sway stiffnesses k/k0 with a bootstrap CI (``bootstrap``
    draws, default 200), then each storey's crack depth at ``crack_position`` (xi along the
    column; the scene's storey_crack_positions, else the base), and what one frequency per storey
    cannot tell apart (depth from position) - master.analysis.identify.identify_sway.

    Give either ``frequencies`` [Hz] (lowest first) or ``run``, a run folder whose floors'
    accelerations give ``modes`` of them (H1 from the base, or ``output_only`` peak picking
    without ``excitation_hz``). The frame is ``scene``'s [structure], else the run's own
    scene.toml, else the paper's. Bounded least squares with a linearised uncertainty
    (``noise``: the frequencies' relative uncertainty) and optionally a parametric ``bootstrap``;
    ``identifiability`` says which storeys the frequencies cannot tell apart. ``true`` (or the
    scene's own a/h) is shown beside the estimate. ``out``: JSON there and the plot beside it.
    """
    from master.analysis.identify import frequencies_from_run, n_storeys_of, reference_ratios
    from master.analysis.identify import identify as invert

    if direction not in ("vertical", "horizontal"):
        raise ConfigError(
            f"identify: direction = {direction!r} is not allowed: expected 'vertical' or 'horizontal'"
        )
    if direction == "horizontal" and uniform:
        raise ConfigError(
            "identify: uniform is for the axial inversion; in sway each storey's stiffness is identified"
        )
    if crack_position is not None and direction != "horizontal":
        raise ConfigError("identify: crack_position is for direction = 'horizontal' (axially a crack's place "
                          "does not matter)")  # fmt: skip

    structure, reference = {}, None
    scene_file, label = scene, "the scene's a/h"
    if scene is None and run is not None and (Path(run) / "scene.toml").is_file():
        scene_file, label = Path(run) / "scene.toml", "the run's a/h (its scene.toml)"
    if scene_file is not None:
        plan = load_scene(scene) if scene is not None else _structure_of_run_scene(Path(scene_file))
        if len(plan.structures) > 1:
            raise ConfigError(
                f"identify: {scene_file} sweeps {len(plan.structures)} structures; give the scene with the "
                "one whose frame to invert"
            )
        frame = next(iter(plan.structures.values()), {})
        structure = {k: v for k, v in frame.items() if k != "storey_crack_depth_ratios"}
        if direction == "horizontal" and crack_position is None and "storey_crack_positions" in frame:
            crack_position = float(str(frame["storey_crack_positions"]).split()[0])
        if "storey_crack_depth_ratios" in frame:  # the run's own a/h: shown for comparison
            reference = (label, frame["storey_crack_depth_ratios"])
    if true is not None:
        reference = ("true a/h", true)
    if reference is not None:  # checked before the inversion runs
        reference = (reference[0], reference_ratios(reference[1], n_storeys_of(structure)))
    if (frequencies is None) == (run is None):
        raise ConfigError("identify: give either frequencies F1 F2 ... [Hz] or a run folder")
    if bootstrap == 1:
        raise ConfigError(
            "bootstrap = 1 is not allowed: expected 0 (none) or at least 2 draws (a spread needs two)"
        )
    estimate = None
    if run is not None:
        try:
            t_s, signals, summ = rundir.read_run(Path(run))
        except ValueError as err:
            raise ConfigError(f"identify: {err}") from None
        from master.analysis.identify import sway_frequencies_from_run

        estimator = sway_frequencies_from_run if direction == "horizontal" else frequencies_from_run
        estimate = estimator(
            t_s, signals, modes, output_only=output_only, excitation_hz=excitation_hz, nperseg=nperseg,
            where=str(run),
        ) | {"run": str(run), "scene": summ.get("scene")}  # fmt: skip
        frequencies = estimate["frequencies_hz"]
    if direction == "horizontal":
        from master.analysis.identify import identify_sway

        result = identify_sway(frequencies, structure, noise_rel=noise, bootstrap=bootstrap or 200,
                               crack_position=crack_position)  # fmt: skip
    else:
        result = invert(frequencies, structure, noise_rel=noise, uniform=uniform, bootstrap=bootstrap)
    result["estimate"] = estimate
    if reference is not None:
        result["reference"] = {"label": reference[0], "crack_depth_ratios": reference[1]}
    if out is not None:
        from master.output.plots import plot_identification, plot_identification_sway

        out = Path(out)
        atomic_write(out, lambda p: p.write_text(json.dumps(result, indent=2)), make_parents=True)
        plot = plot_identification_sway if direction == "horizontal" else plot_identification
        result["written"] = [str(out), str(plot(result, out.with_suffix(".png")))]
    return result


def _structure_of_run_scene(path: Path) -> Plan:
    """The [structure] (and [sweep]) of a run folder's scene.toml, as a plan: the rest (records,
    soil) may point at files relative to a folder the run no longer knows."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise ConfigError(f"identify: {path} cannot be read as a scene ({err}); give a scene") from None
    if "structure" not in data:
        raise ConfigError(f"identify: {path} has no [structure]: the run had no frame to identify")
    return scenes.plan_from_dict({k: data[k] for k in ("structure", "sweep") if k in data}, name="run")


# -- the FMUs ---------------------------------------------------------------------------------


def build_fmus(which: list[str] | None = None, *, out: str | Path | None = None,
               frame_output_nodes: int | None = None) -> list[Path]:  # fmt: skip
    """Build the FMUs (both, or those named: CrackedFrame, SoilDeposit) into ``out`` (default:
    fmus/ of a checkout, else the user's cache); ``frame_output_nodes`` sets how many frame
    nodes the CrackedFrame FMU outputs. Returns their paths."""
    from master.fmu.build import FMU_DIR, SPECS, build_fmu, fmu_path

    out_dir = Path(out) if out else FMU_DIR
    unknown = [w for w in (which or []) if w not in SPECS]
    if unknown:
        raise ConfigError(
            f"build-fmus: {unknown[0]!r} is not an FMU of this project; expected {', '.join(SPECS)}"
        )
    if frame_output_nodes is not None and not 1 <= frame_output_nodes <= 1000:
        raise ConfigError(f"frame_output_nodes = {frame_output_nodes} is not allowed: expected 1..1000")
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"out = {str(out_dir)!r} is a file; expected a folder for the FMUs")
    try:  # here, not in the build's own process (which printed a traceback)
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(
            f"out = {str(out_dir)!r} cannot be made a folder for the FMUs: {err.strerror}"
        ) from None
    paths = []
    for name in which or list(SPECS):
        layout = (
            {"output_nodes": frame_output_nodes} if name == "CrackedFrame" and frame_output_nodes else None
        )
        paths.append(build_fmu(SPECS[name], fmu_path(SPECS[name], out_dir), layout))
    return paths


def fmu_info(fmu: str | Path) -> tuple[str, list[tuple]]:
    """An FMU's variables: (a header line, rows of causality, name, type, unit, start, description)."""
    from master.fmu.info import describe

    return describe(Path(fmu))


def fmu_environment() -> dict[str, str]:
    """The environment a non-Python FMI host needs for FMUs built without the C shim."""
    from master.fmu.env import environment

    return environment()


def export_ssp(scene: SceneLike, path: str | Path) -> Path:
    """The scene as an SSP 1.0 package (SystemStructure.ssd, parameter sets, both FMUs) for
    other SSP engines."""
    from master.cosim.ssp import export_ssp as export

    out = Path(path)
    if out.is_dir():
        raise ConfigError(f"export-ssp: {str(path)!r} is a folder; expected the path of the .ssp file")
    return export(load_scene(scene), out)


def shipped_scenes() -> list[tuple[str, str]]:
    """(name, one-line description) of every shipped scene."""
    return scenes.shipped_scenes()
