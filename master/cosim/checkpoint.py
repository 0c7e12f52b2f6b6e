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
from sandframe_common.errors import ConfigError

PATTERN = "checkpoint-k*.npz"


def write(run_dir: Path, k: int, t_s: float, loop_state: dict, fmu_states: dict[str, bytes]) -> Path:
    """Write checkpoint ``k`` (time ``t_s``) of a run into ``run_dir``, atomically."""
    path = Path(run_dir) / f"checkpoint-k{k:09d}.npz"
    meta = {"k": k, "t_s": t_s, "values": loop_state["values"], "a_prev": loop_state["a_prev"]}
    arrays = {f"loop/{name}": a for name, a in loop_state["arrays"].items()}
    arrays.update({f"fmu/{name}": np.frombuffer(blob, dtype=np.uint8) for name, blob in fmu_states.items()})
    return atomic_write(path, lambda tmp: np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays))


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


def read(run_dir: Path, t_s: float | None = None, step_s: float | None = None) -> dict:
    """A checkpoint read back (the latest, or the one at ``t_s``): step, time, loop state, FMU states."""
    path = find(run_dir, t_s, step_s)
    try:
        with np.load(path, allow_pickle=False) as arc:
            meta = json.loads(str(arc["meta"]))
            loop = {n[5:]: arc[n] for n in arc.files if n.startswith("loop/")}
            fmus = {n[4:]: arc[n].tobytes() for n in arc.files if n.startswith("fmu/")}
    except Exception as err:  # noqa: BLE001 - a damaged file: say which
        raise ConfigError(f"resume: {path} cannot be read ({type(err).__name__}: {err})") from None
    return {
        "path": str(path),
        "k": int(meta["k"]),
        "t_s": float(meta["t_s"]),
        "loop": {"k": int(meta["k"]), "values": meta["values"], "a_prev": meta["a_prev"], "arrays": loop},
        "fmus": fmus,
    }
