"""A run with a horizontal base motion, through the FMUs as a user runs it: its signals, units,
summary per component and plots."""

import json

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


def test_the_plane_base_is_there_to_choose_and_slips_more(tmp_path):
    rough = sandframe.run(scene(), out=tmp_path, progress=False).summary["horizontal"]
    plane = sandframe.run(scene(base_contact="plane"), out=tmp_path, progress=False).summary["horizontal"]
    assert plane["base_contact"] == "plane" and plane["fixed_grains"] == 0
    assert (
        plane["base_slip_m"]["peak"] > rough["base_slip_m"]["peak"]
    )  # (the ratio: docs, the deposit in shear)
