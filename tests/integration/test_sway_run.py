"""A structure that sways: both base components into one structure, through the FMUs as a
user runs it, against the monolithic reference, and exported as SSP with both connections."""

import zipfile

import numpy as np
import pytest

from frame_fmu.config import StructureConfig
from frame_fmu.model import FrameModel
from master.cosim.monolithic import run_monolithic
from master.cosim.run import run_cosim
from master.cosim.scene import SceneError, plan_from_dict
from master.cosim.ssp import export_ssp
from tests.deposits import SMALL_SOIL

TWO = {
    "bedrock": {"kind": "acceleration", "amplitude": 0.5, "frequency_hz": 20.0},
    "bedrock_x": {"kind": "acceleration", "amplitude": 0.5, "frequency_hz": 12.0},
}


def plan(**sections):
    return plan_from_dict({"run": {"duration_s": 0.05, "step_s": 1e-3}, **sections}, name="sway")


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fmus")


@pytest.mark.parametrize("order", ["gauss-seidel", "jacobi"])
def test_soil_x_drives_frame_x_and_cosim_equals_monolithic(fmu_dir, order):
    p = plan(run={"duration_s": 0.05, "step_s": 1e-3, "order": order}, soil=SMALL_SOIL,
             structure={"storey_crack_depth_ratios": 0.6}, **TWO)  # fmt: skip
    assert "node4.displacement_x" in p.signals and "base_shear_force" in p.signals
    co, mono = run_cosim(p, fmu_dir=fmu_dir), run_monolithic(p)
    assert co.complete, co.message
    for s in ("surface_acceleration_x", "node4.displacement_x", "base_shear_force", "node4.displacement"):
        np.testing.assert_allclose(
            co.signals[s], mono.signals[s], rtol=1e-12, atol=1e-12 * np.max(np.abs(mono.signals[s]))
        )
    # the frame's sway is the response to the surface's horizontal acceleration: the same core
    # stepped here on the recorded surface signals reproduces it (the connection is soil x ->
    # frame x, the vertical one unchanged)
    model = FrameModel(StructureConfig.from_parameters({"storey_crack_depth_ratios": (0.6,)}))
    a, a_x = co.signals["surface_acceleration"], co.signals["surface_acceleration_x"]
    lag = 0 if order == "gauss-seidel" else -1
    top = [0.0]
    for k in range(1, a.size):
        j = k + lag
        model.advance((k - 1) * 1e-3, 1e-3, a[j] if j > 0 else 0.0, a_x[j] if j > 0 else 0.0)
        top.append(model.displacement_x_m[-1])
    np.testing.assert_allclose(co.signals["node4.displacement_x"], top, rtol=1e-10,
                               atol=1e-12 * np.max(np.abs(top)))  # fmt: skip
    assert np.max(np.abs(top)) > 0


def test_a_vertical_scene_records_no_sway_outputs():
    p = plan(structure={})
    assert "node4.displacement" in p.signals
    assert not [s for s in p.signals if s.endswith("_x") or s == "base_shear_force"]


def test_a_structure_on_bedrock_takes_the_bedrock_x_directly(fmu_dir):
    p = plan(structure={}, **TWO)
    assert "bedrock_acceleration_x" in p.signals
    co, mono = run_cosim(p, fmu_dir=fmu_dir), run_monolithic(p)
    assert co.complete, co.message
    np.testing.assert_array_equal(co.signals["node4.displacement_x"], mono.signals["node4.displacement_x"])
    assert np.max(np.abs(co.signals["node4.displacement_x"])) > 0
    assert co.info["sway_frequencies_hz"]["structure"][0] == pytest.approx(3.23, abs=0.005)
    for key in ("sway_frequencies_hz", "node_heights_m"):
        np.testing.assert_allclose(co.info[key]["structure"], mono.info[key]["structure"], rtol=1e-12)


def test_a_crack_too_deep_to_sway_is_refused_when_the_base_moves_sideways():
    with pytest.raises(SceneError, match=r"storey_crack_depth_ratios = 0.7 .*cannot sway"):
        plan(structure={"storey_crack_depth_ratios": 0.7}, **TWO)
    plan(structure={"storey_crack_depth_ratios": 0.7})  # vertical only: the axial spring takes it


def test_ssp_export_carries_both_connections(tmp_path):
    ssp = export_ssp(plan(soil=SMALL_SOIL, structure={}, **TWO), tmp_path / "two.ssp")
    with zipfile.ZipFile(ssp) as zf:
        ssd = zf.read("SystemStructure.ssd").decode()
    assert 'startConnector="surface_acceleration" endElement="frame" endConnector="base_acceleration"' in ssd
    assert (
        'startConnector="surface_acceleration_x" endElement="frame" endConnector="base_acceleration_x"' in ssd
    )
    one = export_ssp(plan(soil=SMALL_SOIL, structure={}), tmp_path / "one.ssp")
    with zipfile.ZipFile(one) as zf:
        assert "base_acceleration_x" not in zf.read("SystemStructure.ssd").decode()


def test_the_shipped_two_component_record_runs_end_to_end(tmp_path):
    """record_two_component.toml on the small deposit for 1 s: both PEER files read, each
    component's response spectrum at the surface against the bedrock, the frame moved both ways."""
    import tomllib

    import sandframe
    from master.cosim.scene import SCENE_DIR
    from sandframe_common.records import read_record

    data = tomllib.loads((SCENE_DIR / "record_two_component.toml").read_text())
    t_h, a_h = read_record(SCENE_DIR / data["bedrock_x"]["record_file"], "h")
    t_v, a_v = read_record(SCENE_DIR / data["bedrock"]["record_file"], "v")
    # the documented record: 4 s at 200 per second, H1 peak 0.05 g, UP two thirds of it
    assert t_h[-1] == pytest.approx(4.0) and np.max(np.abs(a_h)) == pytest.approx(0.05 * 9.80665)
    assert np.max(np.abs(a_v)) == pytest.approx(0.05 * 9.80665 * 2 / 3)
    data["soil"], data["run"]["duration_s"] = SMALL_SOIL, 1.0
    for t in ("bedrock", "bedrock_x"):
        data[t]["record_file"] = str(SCENE_DIR / data[t]["record_file"])
    s = sandframe.run(data, out=tmp_path, progress=False).summary
    assert s["complete"], s["message"]
    for block in (s["site_response"], s["horizontal"]["site_response"]):
        assert "response_spectrum" in block and "arias" in block
    assert s["peak"]["node4.displacement_x"] > 0 and s["peak"]["node4.displacement"] > 0
    assert s["peak"]["base_shear_force"] > 0
    sway = s["sway"]["structure"]
    assert sway["node_heights_m"] == [3.0, 6.0, 9.0, 12.0]
    # interstorey drift: the first storey's is its floor's sway over its 3 m
    assert sway["peak_drift_ratio"][0] == pytest.approx(s["peak"]["node1.displacement_x"] / 3.0)
    assert all(d > 0 for d in sway["peak_drift_ratio"])
    folder = next(tmp_path.iterdir())
    assert (folder / "structure_x.png").is_file()


def test_the_shipped_sway_sweep_on_bedrock_plots_the_direction_that_moved(tmp_path):
    """record_sway_bedrock.toml (1 s of it): the horizontal record alone into the intact and the
    damaged frame. The sweep draws sway, not the axial top displacement that stayed at zero, and
    each member's base shear is bounded by its floors' mass times their peak acceleration."""
    import tomllib

    import sandframe
    from master.cosim.scene import SCENE_DIR

    data = tomllib.loads((SCENE_DIR / "record_sway_bedrock.toml").read_text())
    data["run"]["duration_s"] = 1.0
    data["bedrock_x"]["record_file"] = str(SCENE_DIR / data["bedrock_x"]["record_file"])
    result = sandframe.run(data, out=tmp_path, progress=False)
    s = result.summary
    assert s["complete"], s["message"]
    folder = next(tmp_path.iterdir())
    assert (folder / "sweep_top_displacement_x.png").is_file() and (folder / "peak_vs_sweep_x.png").is_file()
    assert not (folder / "sweep_top_displacement.png").exists()  # axially nothing moved
    masses = [st.floor_mass_kg for st in StructureConfig.from_parameters({}).frame.storeys]
    for label in ("storey_crack_depth_ratios=0.0", "storey_crack_depth_ratios=0.6"):
        assert s["peak"][f"{label}/node4.displacement"] == 0
        sway = s["sway"][label]
        assert sway["peak_top_displacement_x_m"] > 0
        # base shear = the floors' inertia forces m_j a_j (absolute) at any instant, so its peak
        # is at most the sum of each floor's mass times its peak absolute acceleration
        bound = sum(
            m * np.max(np.abs(result.signals[f"{label}/node{j + 1}.acceleration_x"]))
            for j, m in enumerate(masses)
        )
        assert 0 < sway["peak_base_shear_n"] <= bound * (1 + 1e-9)


def test_a_run_shaken_only_sideways_draws_the_sway_not_a_still_axial_response(tmp_path):
    import sandframe

    scene = {"run": {"duration_s": 0.2, "step_s": 1e-3}, "bedrock_x": TWO["bedrock_x"], "structure": {}}
    s = sandframe.run(scene, out=tmp_path, progress=False).summary
    assert s["complete"], s["message"]
    folder = next(tmp_path.iterdir())
    assert (folder / "structure_x.png").is_file()
    assert not (folder / "structure.png").exists()
