"""Scenes with a horizontal base motion: [bedrock_x], alone or beside [bedrock]."""

import pytest

from master.cosim.scene import SceneError, plan_from_dict
from tests.deposits import SMALL_SOIL

X_NOISE = {"kind": "white_noise", "amplitude": 0.2, "band_low_hz": 10.0, "band_high_hz": 100.0}


def test_bedrock_x_alone_moves_the_base_sideways_only():
    plan = plan_from_dict({"run": {"duration_s": 0.5}, "bedrock_x": X_NOISE, "soil": SMALL_SOIL})
    params = plan.soil_parameters()
    assert params["excitation_kind"] == "none" and params["amplitude"] == 0.0
    assert params["x_excitation_kind"] == "white_noise" and params["x_amplitude"] == 0.2
    assert params["x_signal_duration_s"] == 0.5  # the whole run, as for [bedrock]
    assert {"surface_acceleration_x", "base_acceleration_x", "base_slip_x"} <= set(plan.signals)


def test_two_components_keep_each_table():
    plan = plan_from_dict({"run": {"duration_s": 0.5}, "bedrock": {"kind": "acceleration", "amplitude": 0.3,
                           "frequency_hz": 15.0}, "bedrock_x": X_NOISE, "soil": SMALL_SOIL})  # fmt: skip
    params = plan.soil_parameters()
    assert (params["excitation_kind"], params["frequency_hz"]) == ("acceleration", 15.0)
    assert params["x_excitation_kind"] == "white_noise"


def test_a_vertical_scene_records_no_horizontal_signal():
    plan = plan_from_dict({"soil": SMALL_SOIL})
    assert plan.bedrock_x is None and not plan.horizontal
    assert not [s for s in plan.signals if s.endswith("_x")]
    assert "x_excitation_kind" not in plan.soil_parameters()


def test_bedrock_x_is_refused_where_it_cannot_act():
    # a structure on bedrock takes [bedrock_x] directly (it sways); the vertical base is still
    on_bedrock = plan_from_dict({"bedrock_x": X_NOISE, "structure": {}})
    assert on_bedrock.bedrock["kind"] == "none" and "bedrock_acceleration_x" in on_bedrock.signals
    with pytest.raises(SceneError, match=r"bedrock_x.kind is missing"):
        plan_from_dict({"bedrock_x": {"amplitude": 1.0}, "soil": SMALL_SOIL})
    with pytest.raises(SceneError, match=r"bedrock_x.frequency_hz is not allowed with kind = 'white_noise'"):
        plan_from_dict({"bedrock_x": {**X_NOISE, "frequency_hz": 3.0}, "soil": SMALL_SOIL})
    with pytest.raises(SceneError, match=r"bedrock_x.band_high_hz = 900 Hz .* Nyquist"):
        plan_from_dict({"bedrock_x": {**X_NOISE, "band_high_hz": 900.0}, "soil": SMALL_SOIL})
    with pytest.raises(SceneError, match=r"soil.x_amplitude is not a known key"):
        plan_from_dict({"soil": {**SMALL_SOIL, "x_amplitude": 1.0}})
    with pytest.raises(SceneError, match=r"soil: base_contact = 'glued' is not allowed"):
        plan_from_dict({"bedrock_x": X_NOISE, "soil": {**SMALL_SOIL, "base_contact": "glued"}})


def test_a_horizontal_scene_with_a_structure_records_its_sway():
    plan = plan_from_dict({"bedrock_x": X_NOISE, "soil": SMALL_SOIL, "structure": {}})
    assert not any("vertical motion only" in w for w in plan.warnings)
    assert {"node4.displacement_x", "base_shear_force", "node4.displacement"} <= set(plan.signals)


def test_a_record_file_for_bedrock_x_is_taken_from_the_scene_folder(tmp_path):
    (tmp_path / "h.csv").write_text("0,0\n0.01,0.5\n0.02,0\n")
    with pytest.raises(
        SceneError,
        match=r"bedrock_x.record_file: the record covers t = 0 .. 0.02 s but the run needs 0 .. 0.1 s",
    ):
        plan_from_dict({"run": {"duration_s": 0.1}, "bedrock_x": {"kind": "record", "record_file": "h.csv"},
                        "soil": SMALL_SOIL}, base_dir=tmp_path)  # fmt: skip
    plan = plan_from_dict({"run": {"duration_s": 0.1}, "bedrock_x": {"kind": "record", "record_file": "h.csv",
                           "record_pad": True}, "soil": SMALL_SOIL}, base_dir=tmp_path)  # fmt: skip
    assert plan.soil_parameters()["x_record_file"] == str(tmp_path / "h.csv")


def test_a_bad_record_is_named_by_the_table_the_user_wrote_it_in(tmp_path):
    (tmp_path / "bad.csv").write_text("0,0\n0.01,0.5\n0.02\n")
    for table in ("bedrock", "bedrock_x"):
        with pytest.raises(
            SceneError, match=rf"^{table}.record_file = .*bad.csv' is not allowed: line 3 has 1 column"
        ):
            plan_from_dict({"run": {"duration_s": 0.02}, table: {"kind": "record", "record_file": "bad.csv"},
                            "soil": SMALL_SOIL}, base_dir=tmp_path)  # fmt: skip
