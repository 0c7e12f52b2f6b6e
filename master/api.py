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
from sandframe_common.errors import ConfigError, SandframeWarning, SetupError, warn

__all__ = [
    "Result",
    "SandframeWarning",
    "StudyResult",
    "deposit",
    "load_scene",
    "read_run",
    "resume",
    "run",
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
    if isinstance(scene, Mapping):
        data = json.loads(json.dumps(scene))  # a deep copy of plain data; refuses what TOML cannot hold
        base = Path(base_dir) if base_dir is not None else Path.cwd()
        plan = scenes.plan_from_dict(data, name=name or "scene", base_dir=base)
        plan = dataclasses.replace(plan, source_text=tomli_w.dumps(data), source_dir=str(base.resolve()))
    else:
        plan = scenes.load(scene)
    for w in plan.warnings:
        warn(w)
    return plan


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
    state = checkpoints.read(run_dir)
    for w in plan.warnings:
        warn(w)
    return _execute(plan, run_dir, False, progress, plots, checkpoint=(every, run_dir, keep), resume=state)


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
    modulus M = rho v_p^2, beside the measured density and coordination.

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
        ``ring_down_s``.

    Returns
    -------
    dict
        What ``deposit.json`` holds.
    """
    from master.studies.deposit import identify_deposit

    plan = load_scene(scene)
    allowed = {"duration_s", "rms_m_s2", "band", "resolution_hz", "seed", "ring_down_s"}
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
    if isinstance(scene, Mapping):
        data, name, base = json.loads(json.dumps(scene)), "study", Path.cwd()
    else:
        path = scenes.resolve(scene)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as err:
            raise scenes.SceneError(f"{path}: not valid TOML: {err}") from None
        name, base = path.stem, path.parent
    if seeds is not None or grid is not None:
        spec = dict(data.get("study", {}))
        if seeds is not None:
            spec["seeds"] = seeds
        if grid is not None:
            spec["grid"] = dict(grid)
        data["study"] = spec
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ConfigError(f"workers = {workers!r} is not allowed: expected an integer >= 1")
    if sum(bool(x) for x in (serial, client is not None, workers)) > 1:
        raise ConfigError("serial, client and workers exclude each other: pick one")
    scheduler = None
    if client is not None:
        scheduler = client if isinstance(client, str) else client.scheduler.address
    plan = parse_study(data, name=name, base_dir=base)

    def go(where: Path) -> StudyResult:
        stats = run_study(plan, where, workers=workers, scheduler=scheduler, serial=serial,
                          progress=progress, retry_failed=retry_failed, plots=plots)  # fmt: skip
        points = {m.key: m.point for m in plan.members}  # the grid's values as given, not as CSV text
        rows = [{**row, **points.get(row["key"], {})} for row in read_members_table(where)]
        return StudyResult(rows, stats, where if out is not None else None)

    if out is not None:
        from master.studies.study import study_dir

        return go(study_dir(Path(out), plan.name))
    with tempfile.TemporaryDirectory(prefix="sandframe-study-") as tmp:
        return go(Path(tmp))
