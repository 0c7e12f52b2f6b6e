"""The CLI as a user runs it: a run folder with CSV (units), JSON and plots; clear errors."""

import json

from master.cli import main


def test_run_writes_a_fresh_folder_each_time(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text(
        "[run]\nduration_s = 0.02\nstep_s = 1e-3\n[structure]\nstorey_crack_depth_ratios = 0.6\n"
    )
    assert main(["run", str(scene), "--out", str(tmp_path / "runs"), "--quiet"]) == 0
    assert main(["run", str(scene), "--out", str(tmp_path / "runs"), "--quiet"]) == 0
    runs = sorted((tmp_path / "runs").iterdir())
    assert len(runs) == 2  # the second run did not overwrite the first
    header = (runs[0] / "results.csv").read_text().splitlines()[0]
    assert header.startswith("time [s],") and "node4.displacement [m]" in header
    summary = json.loads((runs[0] / "summary.json").read_text())
    assert summary["complete"] and summary["fmus"] == ["CrackedFrame"]
    assert (runs[0] / "structure.png").stat().st_size > 1000


def test_bad_scene_is_one_clear_line_and_exit_2(tmp_path, capsys):
    scene = tmp_path / "bad.toml"
    scene.write_text("[structure]\nstorey_crack_depth_ratios = 1.5\n")
    assert main(["run", str(scene), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "storey_crack_depth_ratios = 1.5 is not allowed: expected < 1.0" in err
    assert "Traceback" not in err


def test_scenes_lists_the_paper_examples(capsys):
    assert main(["scenes"]) == 0
    out = capsys.readouterr().out
    for name in ("default", "example1_column", "example2_frame_surface", "example3_loose"):
        assert name in out
