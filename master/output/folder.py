"""A run folder's layout, its one owner: where it is made (``runs/<scene>-<YYYYmmdd-HHMMSS>[-n]``
by default), scene.toml (the scene as it ran) and run.json (what a resume needs). Light on
imports: the command line reads its defaults from here at start-up."""

import hashlib
import json
from datetime import datetime
from pathlib import Path

from sandframe_common.atomic import atomic_write
from sandframe_common.errors import ConfigError

RUNS = Path("runs")  # where the commands put run, study and deposit folders by default


def new_run_dir(root: Path, name: str) -> Path:
    """A fresh folder ``root/<name>-<timestamp>[-n]``: a second run never overwrites a first."""
    root = Path(root)
    if root.exists() and not root.is_dir():
        raise ConfigError(f"out (--out) = {str(root)!r} is a file; expected a folder for the run folders")
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    base = root / f"{name}-{stamp}"
    k = 1
    while True:
        path = base if k == 1 else base.with_name(f"{base.name}-{k}")
        try:
            path.mkdir(parents=True)  # atomic: two runs started in the same second get two folders
            return path
        except FileExistsError:
            k += 1


def default_folder(kind: str) -> Path:
    """``runs/<kind>-<timestamp>``: the default folder of a command's output (not made)."""
    return RUNS / f"{kind}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"


def scene_sha256(text: str) -> str:
    """The hash run.json keeps of scene.toml: a resume must continue the scene it started with."""
    return hashlib.sha256(text.encode()).hexdigest()


def input_files(plan) -> list[str]:
    """The files a plan reads besides its scene (a record), as absolute paths."""
    record = (plan.bedrock or {}).get("record_file")
    return [str(Path(record).resolve())] if record else []


def file_sha256(path: Path) -> str:
    """The hash of a file's bytes (a missing file: 'missing')."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return "missing"


def write_scene(
    run_dir: Path, plan, checkpoint_every_steps: int | None = None, keep_checkpoints: int = 0
) -> None:
    """scene.toml (the scene as it ran: `resume` and `identify --run` read it) and, for a
    checkpointed run, run.json: where the scene's relative paths point, the step the
    checkpoints count in and the scene's hash."""
    text = plan.source_text
    if text is None:
        if checkpoint_every_steps is not None:
            raise ConfigError(
                "checkpoints need the scene as it was given (a resume reads it back); this plan was "
                "changed in Python (with_changes): run it without checkpoints, or from a file or dict"
            )
        return
    atomic_write(run_dir / "scene.toml", lambda p: p.write_text(text, encoding="utf-8"))
    if checkpoint_every_steps is not None:
        run_info = {
            "scene_dir": plan.source_dir,
            "name": plan.name,
            "checkpoint_every_steps": checkpoint_every_steps,
            "step_s": plan.step_s,
            "keep_checkpoints": keep_checkpoints,
            "scene_sha256": scene_sha256(text),
            # the files the scene names: a resume must read the same inputs
            "inputs_sha256": {path: file_sha256(Path(path)) for path in input_files(plan)},
        }
        atomic_write(run_dir / "run.json", lambda p: p.write_text(json.dumps(run_info, indent=2)))


def read_scene_for_resume(run_dir: Path) -> tuple[dict, dict]:
    """(the scene's tables, run.json) of a checkpointed run folder, refused when it is not one
    or when scene.toml was edited after the run started (one run labelled complete must not mix
    two scenes)."""
    import tomllib

    run_dir = Path(run_dir)
    try:
        run_info = json.loads((run_dir / "run.json").read_text())
        text = (run_dir / "scene.toml").read_text(encoding="utf-8")
        run_info["name"], run_info["scene_dir"]  # noqa: B018  (each key named in its refusal)
        run_info["checkpoint_every_steps"] = int(run_info["checkpoint_every_steps"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        why = f"run.json lacks {err}" if isinstance(err, KeyError) else str(err)
        raise ConfigError(f"resume: {str(run_dir)!r} is not a checkpointed run folder ({why})") from None
    if scene_sha256(text) != run_info.get("scene_sha256", scene_sha256(text)):
        raise ConfigError(
            f"resume: {run_dir / 'scene.toml'} was changed after the run started: a resumed run continues "
            "the scene it started with (one run labelled complete must not mix two); restore the file, "
            "or start a new run of the edited scene"
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"resume: {run_dir / 'scene.toml'} is not valid TOML ({err})") from None
    for path, digest in (run_info.get("inputs_sha256") or {}).items():
        now = file_sha256(Path(path))
        if now != digest:
            what = "is gone" if now == "missing" else "was changed"
            raise ConfigError(
                f"resume: {path}, which the scene reads, {what} after the run started: a resumed run "
                "would mix two inputs under one label; restore the file, or start a new run"
            )
    return data, run_info
