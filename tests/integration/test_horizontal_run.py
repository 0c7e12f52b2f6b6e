"""A run with a horizontal base motion, through the FMUs as a user runs it: its signals, units,
summary per component and plots."""

import json

import pytest

import sandframe
from tests.deposits import SMALL_SOIL


def scene(**soil):
    return {
        "run": {"duration_s": 1.0, "step_s": 1e-3},
        "bedrock_x": {"kind": "white_noise", "amplitude": 0.2, "band_low_hz": 5.0, "band_high_hz": 200.0},
        "soil": {**SMALL_SOIL, **soil},
    }


def test_horizontal_run_reports_each_component_and_the_base(tmp_path):
    result = sandframe.run(scene(), out=tmp_path, progress=False)
    folder = next(tmp_path.iterdir())
    header = (folder / "results.csv").read_text().splitlines()[0]
    assert "surface_acceleration_x [m/s2]" in header and "base_slip_x [m]" in header
    summary = json.loads((folder / "summary.json").read_text())
    h = summary["horizontal"]
    assert h["base_contact"] == "rough" and h["fixed_grains"] > 0
    assert h["bedrock_start"].startswith("white noise from rest")
    # the rough base carries the shear: its lowest free grains move with it
    assert h["base_slip_m"]["peak_over_base_peak_displacement"] < 0.01
    f1 = h["site_response"]["resonances"]["resonances"][0]
    assert f1["coherent"] and 20.0 < f1["frequency_hz"] < 200.0
    assert "site_response" not in summary  # the vertical base stayed at rest: no vertical site response
    assert (folder / "site_response_x.png").is_file() and (folder / "accelerations_x.png").is_file()
    assert result.summary["horizontal"]["base_contact"] == "rough"


@pytest.mark.slow  # two more runs through the FMUs (20 s): .ci/run runs it
def test_the_plane_base_is_there_to_choose_and_slips_more(tmp_path):
    rough = sandframe.run(scene(), out=tmp_path, progress=False).summary["horizontal"]
    plane = sandframe.run(scene(base_contact="plane"), out=tmp_path, progress=False).summary["horizontal"]
    assert plane["base_contact"] == "plane" and plane["fixed_grains"] == 0
    assert (
        plane["base_slip_m"]["peak"] > rough["base_slip_m"]["peak"]
    )  # (the ratio: docs, the deposit in shear)


@pytest.mark.slow  # a four-layer run through the FMUs (10 s): .ci/run runs it
def test_a_horizontal_run_with_probes_has_its_shear_profile(tmp_path):
    """Each layer's shear strain between the probes, and the horizontal accelerations with depth."""
    s = scene(n_layers=4, record_probes=True)
    result = sandframe.run(s, out=tmp_path, progress=False)
    profile = result.summary["horizontal"]["site_response"]["depth_profile"]
    assert profile["strain_convention"].startswith("shear")
    assert [p["point"] for p in profile["points"]] == ["bedrock", "probe1", "probe2", "probe3", "surface"]
    strains = [layer["peak_strain"] for layer in profile["layers"]]
    assert len(strains) == 4 and all(0.0 < e < 1e-3 for e in strains)
    # the accelerations grow up the column below its first mode, the bedrock's its base's
    assert profile["points"][0]["peak_acceleration_m_s2"] == result.summary["peak"]["base_acceleration_x"]
    assert (next(tmp_path.iterdir()) / "depth_profile_x.png").is_file()
