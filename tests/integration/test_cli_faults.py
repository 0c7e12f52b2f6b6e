"""Faults users cause every day, through the command line: Ctrl-C, bad paths, bad files."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from master.cli import main
from tests.deposits import soil_table

ROOT = Path(__file__).resolve().parents[2]
LONG_SCENE = (
    """
[run]
duration_s = 10.0
step_s = 1e-3
"""
    + soil_table()
    + """[structure]
structure_kind = "frame"
"""
)


@pytest.mark.parametrize(
    ("mode", "sig", "code", "why"),
    [
        pytest.param([], signal.SIGINT, 130, "interrupted by the user (Ctrl-C)", id="cosim"),
        # What kill, timeout and batch schedulers send: it lost everything (rc 143, no files)
        pytest.param([], signal.SIGTERM, 143, "terminated (SIGTERM)", id="sigterm"),
        pytest.param(
            ["--monolithic"], signal.SIGINT, 130, "interrupted by the user (Ctrl-C)", id="monolithic",
            marks=pytest.mark.slow,
        ),
    ],
)  # fmt: skip
def test_ctrl_c_or_sigterm_stops_cleanly_writes_what_was_computed(mode, sig, code, why, tmp_path):
    scene = tmp_path / "long.toml"
    scene.write_text(LONG_SCENE)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-m", "master.cli", "run", str(scene), "--out", str(tmp_path / "runs"), *mode]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # Wait until it is stepping (the first progress line), then press Ctrl-C once.
    deadline = time.time() + 240
    seen = ""
    while time.time() < deadline:
        line = proc.stderr.readline()
        seen += line
        if " %  t = " in line or not line:
            break
    time.sleep(0.5)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    err = seen + err
    assert proc.returncode == code, err
    assert "Traceback" not in err and "returned fatal" not in err
    (run_dir,) = (tmp_path / "runs").iterdir()
    info = json.loads((run_dir / "summary.json").read_text())
    assert info["complete"] is False and info["interrupted"] is True
    assert why in info["message"]
    rows = (run_dir / "results.csv").read_text().splitlines()
    assert 2 < len(rows) < 10002  # header + what was computed, not the whole run
    assert len(list(run_dir.glob("*.png"))) >= 2  # the plots of what was computed


def test_out_pointing_at_a_file_fails_before_any_work(tmp_path, capsys):
    target = tmp_path / "afile"
    target.write_text("x")
    t0 = time.perf_counter()
    assert main(["run", "--out", str(target)]) == 2
    assert "is a file; expected a folder" in capsys.readouterr().err
    assert time.perf_counter() - t0 < 20  # refused up front, not after the simulation


def test_a_local_folder_named_like_a_shipped_scene_does_not_shadow_it(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "default").mkdir()
    from master.cosim.scene import SCENE_DIR, resolve

    assert resolve("default") == SCENE_DIR / "default.toml"
    assert main(["run", str(tmp_path / "default"), "--out", str(tmp_path)]) == 2
    assert "is a folder; expected a scene file" in capsys.readouterr().err


@pytest.mark.parametrize("content", [None, b"not a zip"], ids=["missing", "not-zip"])
def test_info_on_a_bad_file_is_one_line(content, tmp_path, capsys):
    path = tmp_path / "x.fmu"
    if content is not None:
        path.write_bytes(content)
    assert main(["info", str(path)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and ("is not a file" in err or "is not an FMU" in err)


def test_export_ssp_onto_a_folder_is_refused(tmp_path, capsys):
    assert main(["export-ssp", "default", "-o", str(tmp_path)]) == 2
    assert "is a folder; expected the path of the .ssp file" in capsys.readouterr().err


CKPT_SCENE = (
    """
[run]
duration_s = 1.0
step_s = 1e-3
[bedrock]
amplitude = 1e-4
"""
    + soil_table()
    + """[structure]
storey_crack_depth_ratios = 0.6
"""
)


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_sigkill_after_a_checkpoint_then_resume_equals_an_uninterrupted_run(tmp_path):
    import numpy as np

    scene = tmp_path / "ck.toml"
    scene.write_text(CKPT_SCENE)
    cli = [sys.executable, "-m", "master.cli"]
    quiet = ["--no-plots", "--quiet"]
    whole = subprocess.run([*cli, "run", str(scene), "--out", str(tmp_path / "whole"), *quiet],
                           cwd=ROOT, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert whole.returncode == 0, whole.stderr
    runs = tmp_path / "killed"
    proc = subprocess.Popen(
        [*cli, "run", str(scene), "--out", str(runs), "--no-plots", "--quiet", "--checkpoint-every", "0.1"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.time() + 300
    while time.time() < deadline and not list(runs.glob("*/checkpoint-k*.npz")) and proc.poll() is None:
        time.sleep(0.02)
    proc.kill()  # SIGKILL: nothing of the run's own cleanup happens
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the run ended before it could be killed"
    (run_dir,) = runs.iterdir()
    assert not (run_dir / "summary.json").exists()
    resumed = subprocess.run([*cli, "resume", str(run_dir), "--no-plots", "--quiet"], cwd=ROOT,
                             capture_output=True, text=True, timeout=600)  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming" in resumed.stderr
    (whole_dir,) = (tmp_path / "whole").iterdir()
    a = np.loadtxt(whole_dir / "results.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(run_dir / "results.csv", delimiter=",", skiprows=1)
    assert a.shape == b.shape == (1001, a.shape[1])
    np.testing.assert_array_equal(b, a)  # the same run, to the last printed digit
    info = json.loads((run_dir / "summary.json").read_text())
    assert info["complete"] is True and info["resumed_from_t_s"] > 0


def checkpointed_run(tmp_path, duration_s: float, every_s: float = 0.1):
    """A run of CKPT_SCENE for ``duration_s`` with a checkpoint every ``every_s``; its folder."""
    base = tmp_path / "base.toml"
    base.write_text(CKPT_SCENE.replace("duration_s = 1.0", f"duration_s = {duration_s}"))
    args = [
        "run",
        str(base),
        "--out",
        str(tmp_path / "a"),
        "--no-plots",
        "--quiet",
        "--checkpoint-every",
        str(every_s),
    ]
    assert main(args) == 0
    (run_dir,) = (tmp_path / "a").iterdir()
    return run_dir


def fork_scene(tmp_path, run_a, t_s: float, old: str = "", new: str = ""):
    """A 0.1 s scene forking ``run_a``'s soil at ``t_s`` (CKPT_SCENE with ``old`` -> ``new``)."""
    fork = tmp_path / "fork.toml"
    text = CKPT_SCENE.replace("duration_s = 1.0", f'duration_s = 0.1\nstart_from = "a/{run_a.name}@{t_s}"')
    fork.write_text(text.replace(old, new) if old else text)
    return fork


def test_a_scene_forks_the_soil_from_a_saved_state(tmp_path):
    import numpy as np

    run_a = checkpointed_run(tmp_path, 0.3)
    # Another structure on the same spun-up deposit, from t = 0.2 s for 0.1 s.
    fork = fork_scene(
        tmp_path, run_a, 0.2, "storey_crack_depth_ratios = 0.6", "storey_crack_depth_ratios = 0.0"
    )
    assert main(["run", str(fork), "--out", str(tmp_path / "a"), "--no-plots", "--quiet"]) == 0
    (run_b,) = [d for d in (tmp_path / "a").iterdir() if d.name.startswith("fork")]
    a = np.genfromtxt(run_a / "results.csv", delimiter=",", names=True)
    b = np.genfromtxt(run_b / "results.csv", delimiter=",", names=True)
    assert b["time_s"][0] == 0.2 and b["time_s"][-1] == 0.3
    # The soil continues exactly as it did in the run it was forked from (deterministic).
    col = "surface_acceleration_ms2"
    np.testing.assert_array_equal(b[col], a[col][200:301])
    assert not np.allclose(b["node4displacement_m"], a["node4displacement_m"][200:301])  # another frame
    info = json.loads((run_b / "summary.json").read_text())
    assert (
        info["start_from"]["t_s"] == 0.2 and "checkpoint-k000000200.npz" in info["start_from"]["checkpoint"]
    )


def test_start_from_a_missing_time_names_the_times_there_are(tmp_path):
    run_a = checkpointed_run(tmp_path, 0.2)
    from master.cosim.scene import SceneError, plan_from_dict

    with pytest.raises(SceneError, match=r"has no checkpoint at t = 0.15 s; it has t = 0.1 s"):
        plan_from_dict({"run": {"start_from": f"{run_a}@0.15"}, "soil": {"n_grains": 240}})


def test_a_fork_with_other_soil_parameters_is_refused_before_it_runs(tmp_path, capsys):
    # The saved state is of one deposit: another friction (or seed, or grain count) is not a
    # fork of it. It used to run on silently (friction) or fail later as 'unstable' (seed).
    run_a = checkpointed_run(tmp_path, 0.2)
    fork = fork_scene(tmp_path, run_a, 0.1, "[structure]", "friction = 0.3\n[structure]")
    assert main(["run", str(fork), "--out", str(tmp_path / "b"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert (
        "soil.friction = 0.3 is not allowed: the saved state is of the deposit with soil.friction = 0.5"
        in err
    )
    assert not (tmp_path / "b").exists()  # refused before any folder or FMU


def test_a_fork_with_another_step_starts_at_the_time_asked_for(tmp_path):
    # Checkpoints are named by the writing run's step index: @0.1 with h = 2 ms used to pick
    # step 50 of the 1 ms run (t = 0.05 s) and list times that do not exist.
    run_a = checkpointed_run(tmp_path, 0.2)
    fork = fork_scene(tmp_path, run_a, 0.1, "step_s = 1e-3", "step_s = 2e-3")
    assert main(["run", str(fork), "--out", str(tmp_path / "b"), "--no-plots", "--quiet"]) == 0
    (run_b,) = (tmp_path / "b").iterdir()
    info = json.loads((run_b / "summary.json").read_text())
    assert (
        info["start_from"]["t_s"] == 0.1 and "checkpoint-k000000100.npz" in info["start_from"]["checkpoint"]
    )
    t = np.loadtxt(run_b / "results.csv", delimiter=",", skiprows=1)[:, 0]
    assert t[0] == pytest.approx(0.1) and t[-1] == pytest.approx(0.2) and t.size == 51


def test_resume_refuses_a_scene_edited_after_the_run_started(tmp_path, capsys):
    run_a = checkpointed_run(tmp_path, 0.2)
    scene = run_a / "scene.toml"
    scene.write_text(scene.read_text().replace("amplitude = 1e-4", "amplitude = 2e-4"))
    assert main(["resume", str(run_a), "--quiet"]) == 2
    assert "scene.toml was changed after the run started" in capsys.readouterr().err
    (run_a / "run.json").write_text("{}")
    assert main(["resume", str(run_a), "--quiet"]) == 2
    assert "run.json lacks 'name'" in capsys.readouterr().err


def test_ctrl_c_while_the_deposit_settles_stops_at_once_with_130(tmp_path):
    # 20 000 grains never settled before (a seed of their own): settling takes minutes; Ctrl-C
    # must end it within a kernel call (<= 5e7 grain-steps), report an interruption, exit 130.
    scene = tmp_path / "big.toml"
    scene.write_text("[run]\nduration_s = 0.01\n[soil]\nn_grains = 20000\nseed = 987654\n[structure]\n")
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [
        sys.executable,
        "-m",
        "master.cli",
        "run",
        str(scene),
        "--out",
        str(tmp_path / "runs"),
        "--no-plots",
    ]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = ""
    while "starting the soil FMU" not in seen:
        line = proc.stderr.readline()
        assert line, seen
        seen += line
    time.sleep(3.0)
    t0 = time.time()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, seen + err
    assert time.time() - t0 < 30
    assert "interrupted by the user (Ctrl-C) while the FMUs started" in err
    assert "Traceback" not in err


def test_a_full_disk_while_writing_the_results_leaves_nothing_mislabeled(tmp_path, monkeypatch, capsys):
    """ENOSPC half-way through results.csv: exit 1 naming the file, no results.csv, no
    summary.json claiming anything, no temporary file left; the same command then succeeds."""
    import errno

    import numpy as np

    scene = tmp_path / "s.toml"
    scene.write_text("[run]\nduration_s = 0.02\n[structure]\nstorey_crack_depth_ratios = 0.6\n")
    out = tmp_path / "runs"
    real_savetxt = np.savetxt

    def full_disk(fname, *args, **kwargs):
        with open(fname, "w") as fh:
            fh.write("time [s],node1")  # half a header, then the disk is full
        raise OSError(errno.ENOSPC, "No space left on device", str(fname))

    monkeypatch.setattr(np, "savetxt", full_disk)
    assert main(["run", str(scene), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    run_dir = next(out.iterdir())
    assert f"{run_dir / 'results.csv'}: No space left on device (nothing written)" in err
    assert [p.name for p in run_dir.iterdir()] == ["scene.toml"]  # the scene; no half file, no summary
    monkeypatch.setattr(np, "savetxt", real_savetxt)
    assert main(["run", str(scene), "--out", str(out), "--quiet"]) == 0
    done = [d for d in out.iterdir() if (d / "summary.json").exists()]
    assert len(done) == 1 and json.loads((done[0] / "summary.json").read_text())["complete"] is True


def test_checkpoints_keep_the_newest_few_and_write_the_recording_once(tmp_path):
    # Every checkpoint used to hold the whole recording so far and none was removed: a 0.6 s
    # run with --checkpoint-every 0.001 left 599 files and 76 MB and ran 2.3x slower.
    from master.cosim import checkpoint as ckpt

    run_dir = checkpointed_run(tmp_path, 0.1, every_s=0.01)
    kept = sorted(p.name for p in run_dir.glob("checkpoint-k*.npz"))
    assert kept == [f"checkpoint-k{k:09d}.npz" for k in (70, 80, 90)]  # the newest 3 of 9
    segments = sorted(run_dir.glob("recording-*.npz"))
    assert len(segments) == 9  # one per checkpoint, each holding only its new samples
    last = ckpt.read(run_dir)
    table = np.loadtxt(run_dir / "results.csv", delimiter=",", skiprows=1)
    rec = last["loop"]["arrays"]
    assert rec["time"].size == 91  # t = 0 .. 0.09 s, from the segments
    np.testing.assert_allclose(rec["time"], table[:91, 0], rtol=0, atol=1e-12)
    total = sum(p.stat().st_size for p in run_dir.glob("*.npz"))
    assert total < 20 * (run_dir / "results.csv").stat().st_size  # a few states, the recording once


def test_a_full_disk_while_drawing_the_plots_names_the_plot_and_leaves_no_half_png(
    tmp_path, monkeypatch, capsys
):
    # It printed 'sandframe: : No space left on device' (no file named) and left half a PNG.
    import errno

    from matplotlib.figure import Figure

    scene = tmp_path / "s.toml"
    scene.write_text("[run]\nduration_s = 0.02\n[structure]\nstorey_crack_depth_ratios = 0.6\n")
    out = tmp_path / "runs"

    def full_disk(self, fname, *args, **kwargs):
        with open(fname, "wb") as fh:
            fh.write(b"\x89PNG")  # a few bytes, then the disk is full
        raise OSError(errno.ENOSPC, "No space left on device", str(fname))

    monkeypatch.setattr(Figure, "savefig", full_disk)
    assert main(["run", str(scene), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    run_dir = next(out.iterdir())
    assert f"{run_dir / 'structure.png'}: No space left on device (nothing written)" in err
    assert not list(run_dir.glob("*.png")) and not list(run_dir.glob(".*tmp*"))


def test_resume_falls_back_over_a_cut_or_refused_newest_checkpoint_and_says_which(tmp_path, capsys):
    # A truncated newest checkpoint, then one whose soil state is damaged: each used to end the
    # resume (with numpy's advice to unpickle "if you trust the file" for the second). Each is
    # named, and the run goes on from the checkpoint before it, to the same results.
    import warnings
    import zipfile

    from master.api import resume

    run_dir = checkpointed_run(tmp_path, 0.3, every_s=0.1)
    whole = np.loadtxt(run_dir / "results.csv", delimiter=",", skiprows=1)
    newest, older = sorted(run_dir.glob("checkpoint-k*.npz"), reverse=True)[:2]
    newest.write_bytes(newest.read_bytes()[:200])  # cut short, as a full disk or a kill leaves it
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = resume(run_dir)
    said = " | ".join(str(w.message) for w in caught)
    assert result.complete and f"{newest} cannot be read" in said and older.name in said
    np.testing.assert_array_equal(np.loadtxt(run_dir / "results.csv", delimiter=",", skiprows=1), whole)

    # the next: a checkpoint whose archive reads but whose soil state is garbage
    newest = sorted(run_dir.glob("checkpoint-k*.npz"))[-1]
    with np.load(newest, allow_pickle=False) as arc:
        kept = {k: arc[k] for k in arc.files}
    kept["fmu/soil"] = np.frombuffer(b"PK\x03\x04 not a state" * 8, dtype=np.uint8)
    np.savez(newest, **kept)
    assert zipfile.is_zipfile(newest)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = resume(run_dir)
    said = " | ".join(str(w.message) for w in caught)
    assert result.complete and "refused its saved state" in said and "falling back" in said
    assert "allow_pickle" not in said and "trust" not in said
    np.testing.assert_array_equal(np.loadtxt(run_dir / "results.csv", delimiter=",", skiprows=1), whole)


def test_resume_refuses_a_record_changed_after_the_run_started(tmp_path, capsys):
    # resume hashed scene.toml but not the files it names: a record overwritten between the run
    # and the resume gave a run of two inputs, marked complete
    record = tmp_path / "rec.csv"
    t = np.arange(0, 0.5001, 1e-3)
    record.write_text(
        "time [s], acceleration [m/s2]\n" + "".join(f"{x:.4f}, {np.sin(40 * x):.6f}\n" for x in t)
    )
    scene = tmp_path / "rec.toml"
    scene.write_text('[run]\nduration_s = 0.2\n[bedrock]\nkind = "record"\nrecord_file = "rec.csv"\n'
                     '[structure]\nstorey_crack_depth_ratios = 0.6\n')  # fmt: skip
    out = tmp_path / "runs"
    assert (
        main(["run", str(scene), "--out", str(out), "--quiet", "--no-plots", "--checkpoint-every", "0.1"])
        == 0
    )
    (run_dir,) = out.iterdir()
    record.write_text(record.read_text().replace("0.0010, ", "0.0010, 9"))
    capsys.readouterr()
    assert main(["resume", str(run_dir), "--quiet", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert f"{record.resolve()}, which the scene reads, was changed after the run started" in err
    record.unlink()
    assert main(["resume", str(run_dir), "--quiet", "--no-plots"]) == 2
    assert "which the scene reads, is gone" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("summary", "why"),
    [("[1, 2]", "summary.json holds a list, not the run's summary"),
     ('{"duration_s": "0.05", "step_s": 0.001}', "summary.json's duration_s is '0.05', not a number")],
)  # fmt: skip
def test_report_on_a_damaged_summary_is_one_line_not_a_traceback(summary, why, tmp_path, capsys):
    scene = tmp_path / "f.toml"
    scene.write_text("[run]\nduration_s = 0.05\n[structure]\n")
    assert main(["run", str(scene), "--out", str(tmp_path), "--quiet", "--no-plots"]) == 0
    (run_dir,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    (run_dir / "summary.json").write_text(summary)
    capsys.readouterr()
    assert main(["report", str(run_dir)]) == 2
    err = capsys.readouterr().err
    assert why in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_build_fmus_into_a_folder_that_cannot_be_made_is_one_line(tmp_path, capsys):
    # it was a traceback from the build's own process (NotADirectoryError in pathlib)
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert main(["build-fmus", "CrackedFrame", "--out", str(blocker / "fmus")]) == 2
    err = capsys.readouterr().err
    assert "cannot be made a folder for the FMUs: Not a directory" in err and "Traceback" not in err
