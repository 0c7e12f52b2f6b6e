"""The CLI as a user runs it: a run folder with CSV (units), JSON and plots; clear errors."""

import json

import pytest

from master.cli import main
from tests.deposits import soil_table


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
    assert "structure: storey_crack_depth_ratios = 1.5 is not allowed: expected 0 <= a/h < 1" in err
    assert "Traceback" not in err


def test_scenes_lists_the_paper_examples(capsys):
    assert main(["scenes"]) == 0
    out = capsys.readouterr().out
    for name in ("default", "example1_column", "example2_frame_surface", "example3_loose"):
        assert name in out


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_reproduce_quick_writes_the_trend_table(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["reproduce", "--quick", "--duration", "0.1", "--quiet", "--out", str(out)]) == 0
    table = (out / "reproduce.md").read_text()
    assert "+34.73 %" in table and "column tip displacement grows with a/h" in table
    rows = json.loads((out / "reproduce.json").read_text())
    # A cracked column is more flexible: its peak relative tip displacement cannot be smaller.
    peaks = list(rows["column_tip_peak_displacement_vs_ah_m"].values())
    assert peaks[-1] > peaks[0]
    for png in ("peak_vs_ah.png", "accelerograms.png", "frame_presets.png"):
        assert (out / png).stat().st_size > 1000
    # every row again over the steady window (default: the second half); a window's peak is
    # never above the whole run's
    assert rows["steady_from_s"] == 0.05 and "steady window (0.05 s to the end)" in table
    whole, steady = (
        rows["column_tip_peak_displacement_vs_ah_m"],
        rows["steady"]["column_tip_peak_displacement_vs_ah_m"],
    )
    assert all(0 < steady[k] <= whole[k] for k in whole)
    assert rows["bedrock_start"].startswith("impulsive")
    # each preset beside its measured density: the frictionless (dense) preparation packs densest
    dens = {p: rows["preset_density"][p]["packing_fraction"]["mean"] for p in ("dense", "medium", "loose")}
    assert dens["dense"] > dens["loose"] and "The presets' measured bulk state" in table


def test_reproduce_with_a_ramped_start_and_a_bad_window(tmp_path, capsys):
    out = tmp_path / "ramp"
    args = ["reproduce", "--quick", "--duration", "0.1", "--quiet", "--out", str(out), "--ramp-cycles", "1"]
    assert main([*args, "--steady-from", "0.1"]) == 2
    assert (
        "steady_from_s = 0.1 s is not allowed: expected 0 <= steady_from_s < 0.1 s" in capsys.readouterr().err
    )
    assert main([*args, "--steady-from", "0.06"]) == 0
    rows = json.loads((out / "reproduce.json").read_text())
    assert rows["bedrock_start"] == "cosine ramp over 1 cycles" and rows["steady_from_s"] == 0.06


def test_fmu_env_and_export_ssp(tmp_path, capsys):
    assert main(["fmu-env", "--shell"]) == 0
    env = capsys.readouterr().out
    assert "export LD_PRELOAD=" in env and "export PYTHONHOME=" in env and "export PYTHONPATH=" in env
    scene = tmp_path / "s.toml"
    scene.write_text(
        "[run]\nduration_s = 0.01\n" + soil_table() + "[structure]\nstorey_crack_depth_ratios = 0.6\n"
    )
    assert main(["export-ssp", str(scene), "-o", str(tmp_path / "s.ssp")]) == 0
    import zipfile

    names = zipfile.ZipFile(tmp_path / "s.ssp").namelist()
    assert {"SystemStructure.ssd", "resources/SoilDeposit.fmu", "resources/CrackedFrame.fmu"} <= set(names)
