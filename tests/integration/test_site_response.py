"""Site-response outputs of a run, a real record format, and `sandframe report` (issue 12)."""

import json

import numpy as np
import pytest

from master.cli import main
from sandframe_common.records import G
from tests.deposits import soil_table


def _at2(path, dt=0.005, n=60, f=20.0, peak_g=0.05):
    t = np.arange(n) * dt
    a = peak_g * np.sin(2 * np.pi * f * t) * np.minimum(1.0, t / 0.05)
    rows = [" ".join(f"{v: .6E}" for v in a[k : k + 5]) for k in range(0, n, 5)]
    head = [
        "PEER NGA STRONG MOTION DATABASE RECORD",
        "synthetic",
        "UNITS OF G",
        f"NPTS=  {n}, DT= {dt:.4f} SEC",
    ]
    path.write_text("\n".join(head + rows) + "\n")
    return t, a


SOIL = soil_table()


def _run(tmp_path, scene_text, name):
    scene = tmp_path / f"{name}.toml"
    scene.write_text(scene_text)
    out = tmp_path / "runs"
    assert main(["run", str(scene), "--out", str(out), "--quiet"]) == 0
    return sorted(out.glob(f"{name}-*"))[-1]


def test_a_soil_run_driven_by_an_at2_record_reports_its_site_response(tmp_path, capsys):
    _at2(tmp_path / "rec.AT2")
    base = '[run]\nduration_s = 0.2\nstep_s = 1e-3\n[bedrock]\nkind = "record"\nrecord_file = "rec.AT2"\n'
    one = _run(tmp_path, base + SOIL, "one")
    two = _run(tmp_path, base.replace('"rec.AT2"\n', '"rec.AT2"\nrecord_scale = 2.0\n') + SOIL, "two")
    b1 = np.loadtxt(one / "results.csv", delimiter=",", skiprows=1)
    b2 = np.loadtxt(two / "results.csv", delimiter=",", skiprows=1)
    head = (one / "results.csv").read_text().splitlines()[0].split(",")
    k = head.index("bedrock_acceleration [m/s2]")
    np.testing.assert_allclose(b2[:, k], 2.0 * b1[:, k], rtol=1e-9, atol=1e-12)  # the input doubles
    assert np.max(np.abs(b1[:, k])) == pytest.approx(0.05 * G, rel=0.05)  # the record's peak, in m/s2
    summary = json.loads((one / "summary.json").read_text())
    site = summary["site_response"]
    assert site["response_spectrum"]["damping"] == 0.05
    assert len(site["response_spectrum"]["psa_surface_m_s2"]) == len(site["response_spectrum"]["period_s"])
    assert site["arias"]["bedrock"]["arias_m_s"] > 0 and (one / "site_response.png").stat().st_size > 1000
    # `sandframe report` recomputes the same numbers from the run's files
    assert main(["report", str(one), "--damping", "0.05"]) == 0
    again = json.loads((one / "summary.json").read_text())["site_response"]
    np.testing.assert_allclose(
        again["response_spectrum"]["psa_surface_m_s2"],
        site["response_spectrum"]["psa_surface_m_s2"],
        rtol=1e-6,
    )
    assert again["arias"]["surface"]["arias_m_s"] == pytest.approx(
        site["arias"]["surface"]["arias_m_s"], rel=1e-6
    )
    assert "PSA ratio surface/bedrock" in capsys.readouterr().out


def test_report_refuses_a_folder_without_a_site_response(tmp_path, capsys):
    run = _run(tmp_path, "[run]\nduration_s = 0.05\n[structure]\nstorey_crack_depth_ratios = 0.6\n", "frame")
    assert main(["report", str(run)]) == 2
    assert "has no finite surface and bedrock accelerations" in capsys.readouterr().err
    assert main(["report", str(tmp_path / "nowhere")]) == 2
    assert "is not a finished run folder" in capsys.readouterr().err


def test_report_refuses_a_truncated_results_file_instead_of_analysing_part_of_it(tmp_path, capsys):
    run = _run(tmp_path, "[run]\nduration_s = 0.1\n" + SOIL, "cut")
    lines = (run / "results.csv").read_text().splitlines(keepends=True)
    (run / "results.csv").write_text("".join(lines[:40]))  # 39 of 101 rows: a copy cut short
    before = (run / "summary.json").read_text()
    assert main(["report", str(run)]) == 2
    err = capsys.readouterr().err
    assert "results.csv ends at t = 0.038 s, but summary.json says the run reached 0.1 s" in err
    assert (run / "summary.json").read_text() == before  # nothing rewritten from the partial file
    # A row cut in the middle (a copy stopped mid-line) is named by its line, in our words
    # (it was numpy's: 'use `usecols` to select a subset and avoid this error').
    lines[5] = lines[5].rsplit(",", 2)[0] + "\n"
    (run / "results.csv").write_text("".join(lines))
    assert main(["report", str(run)]) == 2
    err = capsys.readouterr().err
    assert "results.csv line 6 holds" in err and "usecols" not in err


def test_a_ramped_start_is_reported_and_metrics_come_over_the_steady_window_too(tmp_path):
    from sandframe_common.motion import harmonic_mean_acceleration

    scene = (
        '[run]\nduration_s = 0.3\nstep_s = 1e-3\n[bedrock]\nkind = "displacement"\namplitude = 4e-4\n'
        "frequency_hz = 20.0\nramp_cycles = 2\n" + SOIL
    )
    run = _run(tmp_path, scene, "ramp")
    summary = json.loads((run / "summary.json").read_text())
    assert summary["bedrock_start"] == "cosine ramp over 2 cycles (0.1 s)"
    table = np.loadtxt(run / "results.csv", delimiter=",", skiprows=1)
    head = [h.rsplit(" [", 1)[0] for h in (run / "results.csv").read_text().splitlines()[0].split(",")]
    t, b = table[:, 0], table[:, head.index("bedrock_acceleration")]
    # the soil FMU's base follows the ramped closed form: its step means, exactly
    w = 2 * np.pi * 20.0
    expected = [harmonic_mean_acceleration(0, 4e-4, w, x - 1e-3, x, 0.1) for x in t[1:]]
    np.testing.assert_allclose(b[1:], expected, rtol=1e-9, atol=1e-12)
    steady = summary["steady"]
    assert 0.1 <= steady["from_s"] <= 0.15  # after the ramp, at most half the run
    keep = t >= steady["from_s"]
    s = table[:, head.index("surface_acceleration")]
    assert steady["peak"]["surface_acceleration"] == pytest.approx(np.max(np.abs(s[keep])), rel=1e-9)
    assert steady["rms"]["bedrock_acceleration"] == pytest.approx(np.sqrt(np.mean(b[keep] ** 2)), rel=1e-9)
    assert summary["peak"]["bedrock_acceleration"] >= steady["peak"]["bedrock_acceleration"]
    impulsive = json.loads(
        (_run(tmp_path, scene.replace("ramp_cycles = 2\n", ""), "imp") / "summary.json").read_text()
    )
    assert impulsive["bedrock_start"].startswith("impulsive")


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_identify_from_a_surface_driven_runs_floor_records(tmp_path, capsys):
    """A damaged frame (a/h = 0.6 in every storey) on the shaken deposit: its floor records
    give the first three frequencies, and the uniform a/h comes back."""
    text = (
        '[run]\nduration_s = 2.0\nstep_s = 1e-3\n[bedrock]\nkind = "displacement"\namplitude = 4e-4\n'
        "frequency_hz = 20.0\n"
        + SOIL
        + '[structure]\nstructure_kind = "frame"\nstorey_crack_depth_ratios = 0.6\n'
    )
    run = _run(tmp_path, text, "ident")
    out = tmp_path / "ident.json"
    scene = tmp_path / "ident.toml"
    # 2 s of record: half-record segments (1.95 Hz) resolve the three modes' peaks
    assert main(["identify", "--run", str(run), "--modes", "3", "--scene", str(scene), "--uniform",
                 "--nperseg", "1024", "--out", str(out)]) == 0  # fmt: skip
    r = json.loads(out.read_text())
    exact = [10.53, 30.08, 45.98]  # the model's own frequencies for a/h = 0.6 (frame_frequencies)
    np.testing.assert_allclose(r["estimate"]["frequencies_hz"], exact, rtol=0.1)  # 1.95 Hz bins
    assert abs(r["crack_depth_ratios"][0] - 0.6) < 0.03
    assert "a/h" in capsys.readouterr().out
    # the scene's own a/h is the reference the plot compares with
    assert r["reference"] == {"label": "the scene's a/h", "crack_depth_ratios": [0.6] * 4}
    assert out.with_suffix(".png").stat().st_size > 1000
    # the run folder keeps its scene: without --scene, identify takes the frame and its a/h from it
    assert (run / "scene.toml").read_text() == scene.read_text()
    assert main(["identify", "--run", str(run), "--modes", "3", "--uniform", "--nperseg", "1024",
                 "--out", str(out)]) == 0  # fmt: skip
    again = json.loads(out.read_text())
    assert again["crack_depth_ratios"] == r["crack_depth_ratios"]
    assert again["reference"]["label"] == "the run's a/h (its scene.toml)"
    (run / "scene.toml").write_text("[structure\n")  # a damaged copy: named, not a traceback
    assert main(["identify", "--run", str(run), "--modes", "3", "--uniform"]) == 2
    assert "scene.toml cannot be read as a scene" in capsys.readouterr().err


def test_a_run_with_probes_reports_its_depth_profile_and_report_recomputes_it(tmp_path, capsys):
    soil = SOIL.replace("n_layers = 2", "n_layers = 4") + "record_probes = true\n"
    scene = ('[run]\nduration_s = 0.3\nstep_s = 1e-3\n[bedrock]\nkind = "acceleration"\namplitude = 1.0\n'
             "frequency_hz = 120.0\nramp_cycles = 2\n" + soil)  # fmt: skip
    run = _run(tmp_path, scene, "probes")
    head = (run / "results.csv").read_text().splitlines()[0]
    assert "probe3_displacement [m]" in head and "probe4" not in head
    table = np.loadtxt(run / "results.csv", delimiter=",", skiprows=1)
    cols = head.split(",")
    summary = json.loads((run / "summary.json").read_text())
    assert len(summary["probe_heights_m"]) == 3
    prof = summary["site_response"]["depth_profile"]
    assert [p["point"] for p in prof["points"]] == ["bedrock", "probe1", "probe2", "probe3", "surface"]
    assert [L["layer"] for L in prof["layers"]] == [1, 2, 3, 4]
    # the summary's numbers are the recorded columns' (peak |a| of probe 2; layer 2's strain)
    a2 = table[:, cols.index("probe2_acceleration [m/s2]")]
    assert prof["points"][2]["peak_acceleration_m_s2"] == pytest.approx(np.abs(a2).max(), rel=1e-9)
    u1, u2 = (table[:, cols.index(f"probe{k}_displacement [m]")] for k in (1, 2))
    dz = summary["probe_heights_m"][1] - summary["probe_heights_m"][0]
    assert prof["layers"][1]["peak_strain"] == pytest.approx(np.abs((u2 - u1) / dz).max(), rel=1e-6)
    # below the first mode the amplitude rises from the base up (each layer amplifies)
    peaks = [p["peak_acceleration_m_s2"] for p in prof["points"]]
    assert all(b > a for a, b in zip(peaks, peaks[1:], strict=False))
    steady = summary["steady"]["depth_profile"]
    assert steady["from_s"] >= summary["steady"]["steady_from_s"] - 1e-9
    assert (run / "depth_profile.png").stat().st_size > 1000
    assert main(["report", str(run)]) == 0
    again = json.loads((run / "summary.json").read_text())
    for new, old in zip(again["site_response"]["depth_profile"]["layers"], prof["layers"], strict=True):
        assert new["peak_strain"] == pytest.approx(old["peak_strain"], rel=1e-6)  # from the CSV's 10 digits
    out = capsys.readouterr().out
    assert "peak vertical strain per layer" in out and "depth_profile.png" in out


def test_a_run_without_probes_records_none_and_reports_no_profile(tmp_path):
    run = _run(tmp_path, "[run]\nduration_s = 0.05\n" + SOIL, "plain")
    assert "probe" not in (run / "results.csv").read_text().splitlines()[0]
    summary = json.loads((run / "summary.json").read_text())
    assert "depth_profile" not in summary["site_response"] and "probe_heights_m" not in summary
    assert not (run / "depth_profile.png").exists()
