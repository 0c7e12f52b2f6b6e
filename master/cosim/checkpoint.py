"""Checkpoints of a co-simulated run: the FMUs' serialized states and the recorder's state.

``RUN_DIR/checkpoint-k<step>.npz`` is written atomically (a temporary file, then a rename) at
every checkpoint and kept: a run killed at any moment leaves its earlier checkpoints whole, and
a scene can fork from any of them (``[run] start_from = "RUN_DIR@t"``). It holds the
step index, the loop's last values, every recorded sample so far and each FMU instance's
serialized FMI state (fmi2SerializeFMUstate). ``sandframe resume RUN_DIR`` instantiates the
same FMUs with the same parameters (from RUN_DIR/scene.toml), restores their states and
continues: the results equal an uninterrupted run's.
"""

import json
from pathlib import Path

import numpy as np

from sandframe_common.atomic import atomic_write
from sandframe_common.errors import ConfigError, warn

PATTERN = "checkpoint-k*.npz"
KEEP = 3  # the newest checkpoints kept by default (0: all)
SEGMENTS = "recording-*-*.npz"


def write(
    run_dir: Path, k: int, t_s: float, loop_state: dict, fmu_states: dict[str, bytes],
    segment: tuple[int, dict] | None = None, keep: int = KEEP,
) -> Path:  # fmt: skip
    """Write checkpoint ``k`` (time ``t_s``) of a run into ``run_dir``, atomically: the FMUs'
    states and the loop's, and the recorded samples since the last checkpoint as a segment
    file of their own (``segment``: (first index, arrays); the recording is written once, not
    again in every checkpoint). Then only the newest ``keep`` checkpoints stay (0: all)."""
    run_dir = Path(run_dir)
    if segment is not None and segment[1]["time"].size:
        start, arrays = segment
        stop = start + arrays["time"].size
        seg = run_dir / f"recording-{start:09d}-{stop:09d}.npz"
        atomic_write(seg, lambda tmp: np.savez(tmp, **arrays))
    path = run_dir / f"checkpoint-k{k:09d}.npz"
    meta = {"k": k, "t_s": t_s, "values": loop_state["values"], "a_prev": loop_state["a_prev"],
            "a_prev_x": loop_state.get("a_prev_x", 0.0), "rec": loop_state["rec"]}  # fmt: skip
    arrays = {f"fmu/{name}": np.frombuffer(blob, dtype=np.uint8) for name, blob in fmu_states.items()}
    atomic_write(path, lambda tmp: np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays))
    if keep > 0:
        for old in sorted(run_dir.glob(PATTERN))[:-keep]:
            old.unlink(missing_ok=True)
    return path


def _recording(run_dir: Path, rec: int, path: Path) -> dict:
    """The samples [0, rec) from the run folder's recording segments, checked contiguous."""
    parts, at = [], 0
    for seg in sorted(Path(run_dir).glob(SEGMENTS)):
        start, stop = (int(x) for x in seg.stem.split("-")[1:3])
        if start != at or stop > rec:
            continue  # a segment after this checkpoint (a later one was written), or a repeat
        with np.load(seg, allow_pickle=False) as arc:
            parts.append({n: arc[n] for n in arc.files})
        at = stop
    if at != rec:
        raise ConfigError(
            f"resume: {path} needs the recording up to sample {rec}, but the segments in {run_dir} "
            f"reach {at}: a recording-*.npz file is missing"
        )
    if not parts:
        return {}
    return {n: np.concatenate([p[n] for p in parts]) for n in parts[0]}


def run_step_s(run_dir: Path, default: float | None = None) -> float | None:
    """The communication step the run folder's checkpoints count in (its run.json), or ``default``."""
    try:
        return float(json.loads((Path(run_dir) / "run.json").read_text())["step_s"])
    except (OSError, ValueError, KeyError, TypeError):
        return default


def find(run_dir: Path, t_s: float | None = None, step_s: float | None = None) -> Path:
    """The latest checkpoint of a run folder, or the one at ``t_s`` [s]. Checkpoints are named by
    the step index of the run that wrote them: its own step (run.json) maps ``t_s`` to one,
    ``step_s`` only for a folder that does not record it."""
    files = sorted(Path(run_dir).glob(PATTERN))
    if not files:
        raise ConfigError(f"{str(run_dir)!r} holds no checkpoint: run it with --checkpoint-every S")
    if t_s is None:
        return files[-1]
    step_s = run_step_s(run_dir, step_s)
    k = round(t_s / step_s)
    path = Path(run_dir) / f"checkpoint-k{k:09d}.npz"
    if abs(k * step_s - t_s) > 1e-9 * max(1.0, t_s) or not path.is_file():
        times = ", ".join(f"{int(f.stem.split('-k')[1]) * step_s:g}" for f in files)
        raise ConfigError(f"{str(run_dir)!r} has no checkpoint at t = {t_s:g} s; it has t = {times} s")
    return path


class StateRefused(ConfigError):
    """An FMU refused a checkpoint's saved state (damaged bytes): the resume falls back to the
    checkpoint before it."""

    def __init__(self, path: str, instance: str, why: str):
        super().__init__(f"resume: {path}: FMU instance {instance!r} refused its saved state ({why})")
        self.path = path


def _reason(err: Exception) -> str:
    """A damaged file's reason in our words: numpy's advice to unpickle what it cannot read is
    never given (the project writes no pickles; a file that needs one is not ours)."""
    text = str(err)
    if "allow_pickle" in text or "pickle" in text.lower():
        return "it holds data that is not a checkpoint of this project (damaged or foreign)"
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def read(run_dir: Path, t_s: float | None = None, step_s: float | None = None, skip=()) -> dict:
    """A checkpoint read back (the latest, or the one at ``t_s``): step, time, loop state, FMU
    states. The latest that can be read: a damaged or cut newest one (or one in ``skip``: its
    state was refused) is warned of by name and the one before it is taken; none readable is a
    ConfigError naming each."""
    if t_s is not None:
        return _read_one(find(run_dir, t_s, step_s), run_dir)
    find(run_dir)  # none at all: said so
    problems = []
    for path in sorted(Path(run_dir).glob(PATTERN), reverse=True):
        if str(path) in {str(x) for x in skip}:
            continue
        try:
            state = _read_one(path, run_dir)
        except ConfigError as err:
            problems.append(str(err))
            continue
        for why in problems:
            warn(f"{why}; resuming from the checkpoint before it, {path.name}")
        return state
    raise ConfigError("resume: no checkpoint of " + repr(str(run_dir)) + " can be used: " + "; ".join(
        problems or [f"every one was refused ({', '.join(map(str, skip))})"]))  # fmt: skip


def _read_one(path: Path, run_dir: Path) -> dict:
    try:
        with np.load(path, allow_pickle=False) as arc:
            meta = json.loads(str(arc["meta"]))
            loop = {n[5:]: arc[n] for n in arc.files if n.startswith("loop/")}  # the older layout
            fmus = {n[4:]: arc[n].tobytes() for n in arc.files if n.startswith("fmu/")}
            int(meta["k"]), float(meta["t_s"]), meta["values"], meta["a_prev"]  # noqa: B018 - all there
        if not loop:
            loop = _recording(run_dir, int(meta["rec"]), path)
    except ConfigError:
        raise
    except Exception as err:  # noqa: BLE001 - a damaged file: say which
        raise ConfigError(f"resume: {path} cannot be read ({_reason(err)})") from None
    return {
        "path": str(path),
        "k": int(meta["k"]),
        "t_s": float(meta["t_s"]),
        "loop": {
            "k": int(meta["k"]),
            "values": meta["values"],
            "a_prev": meta["a_prev"],
            "a_prev_x": float(meta.get("a_prev_x", 0.0)),
            "arrays": loop,
        },  # fmt: skip
        "fmus": fmus,
    }
