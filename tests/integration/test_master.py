"""The master end to end: co-simulation vs monolithic, scene validation, effect switches."""

import glob
import os
import tempfile

import numpy as np
import pytest

from master.cosim.monolithic import run_monolithic
from master.cosim.run import run_cosim
from master.cosim.scene import SceneError, plan_from_dict
from tests.deposits import SMALL_SOIL


def scene(**sections):
    base = {"run": {"duration_s": 0.05, "step_s": 1e-3}}
    base.update(sections)
    return plan_from_dict(base, name="test")


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fmus")


@pytest.mark.parametrize("order", ["gauss-seidel", "jacobi"])
def test_cosim_equals_monolithic_to_round_off(fmu_dir, order):
    plan = scene(
        run={"duration_s": 0.05, "step_s": 1e-3, "order": order},
        soil=SMALL_SOIL,
        structure={"storey_crack_depth_ratios": 0.6},
    )
    co = run_cosim(plan, fmu_dir=fmu_dir)
    mono = run_monolithic(plan)
    assert co.complete, co.message
    assert co.instantiated == ["SoilDeposit", "CrackedFrame"]
    for s in ("surface_acceleration", "node4.displacement", "node1.acceleration"):
        np.testing.assert_allclose(
            co.signals[s], mono.signals[s], rtol=1e-12, atol=1e-12 * np.max(np.abs(mono.signals[s]))
        )
    assert np.max(np.abs(co.signals["node4.displacement"])) > 0


def test_probe_signals_cosim_equal_monolithic_and_carry_their_heights(fmu_dir):
    plan = scene(soil={**SMALL_SOIL, "n_layers": 3, "record_probes": True})
    assert plan.n_probes == 2 and "probe2_displacement" in plan.signals
    co, mono = run_cosim(plan, fmu_dir=fmu_dir), run_monolithic(plan)
    assert co.complete, co.message
    for s in ("probe1_acceleration", "probe2_displacement"):
        np.testing.assert_array_equal(co.signals[s], mono.signals[s])
        assert np.max(np.abs(co.signals[s])) > 0
    assert co.info["probe_heights_m"] == mono.info["probe_heights_m"]
    assert (
        0 < co.info["probe_heights_m"][0] < co.info["probe_heights_m"][1] < co.info["surface_band_height_m"]
    )


def test_jacobi_lags_gauss_seidel_by_one_step(fmu_dir):
    # The soil does not feel the frame, so both orders see the same surface signal a(t_k); the
    # frame's input over [t_k, t_k+1] is a(t_k+1) under Gauss-Seidel and a(t_k) under Jacobi.
    # Drive the frame core directly with each and compare (an independent loop, not the master).
    from frame_fmu.config import StructureConfig
    from frame_fmu.model import FrameModel

    gs = run_monolithic(scene(soil=SMALL_SOIL, structure={}))
    ja = run_monolithic(
        scene(run={"duration_s": 0.05, "step_s": 1e-3, "order": "jacobi"}, soil=SMALL_SOIL, structure={})
    )
    surface = gs.signals["surface_acceleration"]
    np.testing.assert_array_equal(ja.signals["surface_acceleration"], surface)
    for result, shift in ((gs, 1), (ja, 0)):
        model = FrameModel(StructureConfig.from_parameters({}))
        top = [0.0]
        for k in range(surface.size - 1):
            model.advance(k * 1e-3, 1e-3, float(surface[k + shift]))
            top.append(float(model.displacement_m[-1]))
        np.testing.assert_allclose(result.signals["node4.displacement"], top, rtol=1e-12, atol=1e-15)
    assert not np.allclose(gs.signals["node4.displacement"], ja.signals["node4.displacement"])


def test_no_soil_scene_instantiates_only_the_frame(fmu_dir):
    plan = scene(structure={})
    res = run_cosim(plan, fmu_dir=fmu_dir)
    assert res.instantiated == ["CrackedFrame"]
    assert "surface_acceleration" not in res.signals
    # Bedrock drives the frame directly: displacement A sin(2 pi 20 t) -> peak a = A w^2.
    assert np.max(np.abs(res.signals["bedrock_acceleration"])) == pytest.approx(
        4e-4 * (40 * np.pi) ** 2, rel=0.01
    )


def test_no_structure_scene_is_soil_only(fmu_dir):
    res = run_cosim(scene(soil=SMALL_SOIL), fmu_dir=fmu_dir)
    assert res.instantiated == ["SoilDeposit"]
    assert not any(s.startswith("node") for s in res.signals)


def test_only_requested_signals_are_recorded(fmu_dir):
    res = run_cosim(scene(structure={}, outputs={"signals": ["node4.displacement"]}), fmu_dir=fmu_dir)
    assert list(res.signals) == ["node4.displacement"]


@pytest.mark.parametrize(
    ("data", "pattern"),
    [
        (
            {"structure": {"storey_crack_depth_ratio": 0.6}},
            r"structure.storey_crack_depth_ratio is not a known key "
            r"\(did you mean 'storey_crack_depth_ratios'\?\)",
        ),
        ({"soil": {"n_grains": "many"}}, r"soil.n_grains = 'many' is not allowed: expected an integer"),
        # Ranges come from the cores' configs (one source of truth), prefixed with the section.
        ({"soil": {"restitution": 1.5}}, r"^soil: restitution = 1.5 is not allowed: expected 0 < e_n <= 1"),
        (
            {"structure": {"storey_crack_depth_ratios": [0.2, 0.3, 0.4, 1.0]}},
            r"^structure: storey_crack_depth_ratios = 1.0 is not allowed: expected 0 <= a/h < 1",
        ),
        ({"sol": {}}, r"\[sol\] is not a known section \(did you mean '\[soil\]'\?\)"),
        ({"run": {"duration_s": 1.0}}, r"needs \[soil\], \[structure\] or both"),
    ],
)
def test_scene_errors_name_key_value_and_range(data, pattern):
    with pytest.raises(SceneError, match=pattern):
        plan_from_dict(data)


def test_fmu_failure_mid_run_ends_cleanly(fmu_dir, tmp_path):
    # A DEM step 20x above the stability limit, allowed on purpose: the soil FMU detects the
    # instability in the first steps and discards; the run ends with what it has, incomplete.
    plan = scene(soil={**SMALL_SOIL, "dt_s": 1e-4, "allow_unstable": True}, structure={})
    before = set(glob.glob(os.path.join(tempfile.gettempdir(), "tmp*")))
    res = run_cosim(plan, fmu_dir=fmu_dir)
    assert not res.complete
    assert "FMU 'soil' returned discard from doStep" in res.message and "unstable" in res.message
    after = set(glob.glob(os.path.join(tempfile.gettempdir(), "tmp*")))
    assert not (after - before)  # every unzip folder removed


def test_sweep_drives_several_frames_from_one_soil_run(fmu_dir):
    plan = plan_from_dict(
        {
            "run": {"duration_s": 0.03, "step_s": 1e-3},
            "soil": SMALL_SOIL,
            "structure": {"structure_kind": "column"},
            "sweep": {"key": "column_crack_depth_ratio", "values": [0.0, 0.6]},
        }
    )
    co = run_cosim(plan, fmu_dir=fmu_dir)
    assert co.instantiated == ["SoilDeposit", "CrackedFrame", "CrackedFrame"]
    intact = co.signals["column_crack_depth_ratio=0.0/node4.displacement"]
    cracked = co.signals["column_crack_depth_ratio=0.6/node4.displacement"]
    # Same base motion, softer column: a larger relative tip displacement.
    assert np.max(np.abs(cracked)) > np.max(np.abs(intact))
    mono = run_monolithic(plan)
    np.testing.assert_allclose(
        cracked, mono.signals["column_crack_depth_ratio=0.6/node4.displacement"], rtol=1e-12, atol=1e-20
    )


def test_accuracy_study_finds_newmark_second_order_and_recommends():
    from master.studies.accuracy import recommend, study

    plan = scene(run={"duration_s": 0.1, "step_s": 2e-3}, structure={"storey_crack_depth_ratios": 0.6})
    res = study(plan, progress=lambda m: None)
    # Frame sub-stepping refines Newmark alone: the observed order must be the scheme's 2.
    assert res["observed_order"]["frame_substep"]["top_disp_rms"] == pytest.approx(2.0, abs=0.2)
    errs = [r["err"]["top_disp_rms"] for r in res["table"] if r["knob"] == "frame_substep"]
    assert errs == sorted(errs, reverse=True)
    rec = recommend(res, 0.01)["per_knob"]["frame_substep"]
    assert rec["max_error"] <= 0.01


def test_frame_fmu_with_two_output_nodes_runs_through_the_master(tmp_path):
    # The master reads the frame's outputs from its modelDescription (it once assumed four).
    from master.fmu.build import FRAME, build_fmu

    build_fmu(FRAME, tmp_path / "CrackedFrame.fmu", {"output_nodes": 2})
    res = run_cosim(scene(structure={}), fmu_dir=tmp_path)
    assert res.complete, res.message
    assert {"node1.displacement", "node2.displacement"} <= set(res.signals)
    assert "node3.displacement" not in res.signals
    mono = run_monolithic(scene(structure={}))
    # Node 2 of 2 is the top floor, which is node 4 of the monolithic reference's four.
    np.testing.assert_allclose(
        res.signals["node2.displacement"], mono.signals["node4.displacement"], rtol=1e-12
    )
