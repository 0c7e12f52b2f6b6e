"""The CrackedFrame FMU through fmpy against the same core run in-process."""

import math
import os

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from frame_fmu.config import ColumnConfig, Crack, FrameConfig, Storey, StructureConfig
from frame_fmu.model import FrameModel
from master.cosim.component import Component, FmuStepError

H = 1e-3


def harmonic(k):
    return 6.3 * math.sin(2 * math.pi * 20 * k * H)


def test_validates_clean(frame_fmu_path):
    assert validate_fmu(str(frame_fmu_path)) == []


def run_fmu(path, params, n_steps, names):
    with Component(path, "frame", params) as comp:
        vr_in = comp.vr(["base_acceleration"])
        vr_out = comp.vr(names)
        out = []
        for k in range(n_steps):
            comp.set_real(vr_in, [harmonic(k)])
            comp.do_step(k * H, H)
            out.append(comp.get_real(vr_out))
    return np.array(out)


def run_core(cfg, n_steps):
    model = FrameModel(cfg)
    out = []
    for k in range(n_steps):
        model.advance(k * H, H, harmonic(k))
        out.append(np.concatenate([model.displacement_m, model.acceleration_m_s2, [model.base_reaction_n]]))
    return np.array(out)


def test_damaged_frame_matches_core(frame_fmu_path):
    names = [f"node{j}.displacement" for j in range(1, 5)] + [f"node{j}.acceleration" for j in range(1, 5)]
    names.append("base_reaction_force")
    fmu = run_fmu(frame_fmu_path, {"storey_crack_depth_ratios": "0.6"}, 500, names)
    storeys = tuple(Storey(floor_mass_kg=m, crack_depth_ratio=0.6) for m in (95e3, 90e3, 90e3, 90e3))
    core = run_core(StructureConfig(frame=FrameConfig(storeys=storeys)), 500)
    # Same code on the same inputs: equal to round-off (the XML start values are %.16g).
    np.testing.assert_allclose(fmu, core, rtol=1e-12, atol=1e-15 * np.max(np.abs(core)))


def test_column_output_nodes_at_quarter_points(frame_fmu_path):
    params = {
        "structure_kind": "column",
        "column_elements": 8,
        "column_crack_depth_ratio": 0.5,
        "column_crack_element": 0,
    }
    with Component(frame_fmu_path, "col", params) as comp:
        heights = comp.get([f"node{j}.height_m" for j in range(1, 5)])
        f1 = comp.get(["frequency_mode1_hz"])[0]
    assert heights == pytest.approx([0.75, 1.5, 2.25, 3.0])
    model = FrameModel(
        StructureConfig(
            kind="column", column=ColumnConfig(n_elements=8, cracks=(Crack(depth_ratio=0.5, element=0),))
        )
    )
    assert f1 == pytest.approx(model.modal.frequency_hz[0], rel=1e-14)


def test_bad_parameter_fails_initialisation_with_message(frame_fmu_path):
    # pythonfmu 0.7 cannot return fmi2Error; a refused parameter is fmi2Fatal from
    # exitInitializationMode (a status no host can miss), with the parameter named in the log.
    comp = Component(frame_fmu_path, "bad", {"storey_crack_depth_ratios": "1.2"})
    with pytest.raises(FmuStepError, match=r"storey_crack_depth_ratios = 1.2 .* 0 <= a/h < 1") as info:
        with comp:
            pass
    assert info.value.status == "fatal"
    assert comp.unzip_directory is None


def test_nan_input_is_refused_with_message(frame_fmu_path):
    with Component(frame_fmu_path, "nan", {}) as comp:
        unzip = comp.unzip_directory
        comp.do_step(0.0, H)
        comp.set({"base_acceleration": float("nan")})
        with pytest.raises(FmuStepError, match=r"base_acceleration = nan at t = 0.001 s") as info:
            comp.do_step(H, H)
        assert info.value.status == "discard"
    assert not os.path.exists(unzip)


def test_model_description_has_default_experiment_and_units(frame_fmu_path, soil_fmu_path):
    from fmpy import read_model_description

    for path in (frame_fmu_path, soil_fmu_path):
        md = read_model_description(str(path))
        assert md.defaultExperiment.stopTime == "1.0" and md.defaultExperiment.stepSize == "0.001"
        for v in md.modelVariables:
            if v.type == "Real" and v.causality in ("input", "output", "parameter"):
                assert v.description and "[" in v.description, v.name  # the unit, in brackets
        # Units the FMI way: declared (SI exponents) and set on the variables, read back by fmpy.
        units = {u.name: u.baseUnit for u in md.unitDefinitions}
        by_name = {v.name: v for v in md.modelVariables}
        if "surface_acceleration" in by_name:
            assert by_name["surface_acceleration"].unit == "m/s2"
            assert by_name["base_force"].unit == "N" and (units["N"].kg, units["N"].m, units["N"].s) == (
                1,
                1,
                -2,
            )
            assert by_name["amplitude"].unit is None  # m, m/s or m/s2 by kind: no single unit
        else:
            assert by_name["node4.displacement"].unit == "m" and by_name["youngs_modulus_pa"].unit == "Pa"
            assert (units["Pa"].kg, units["Pa"].m, units["Pa"].s) == (1, -1, -2)
        assert all(v.unit in units for v in md.modelVariables if v.unit)


def test_output_node_count_is_set_at_build(tmp_path):
    from fmpy import read_model_description

    from master.fmu.build import FRAME, build_fmu

    path = build_fmu(FRAME, tmp_path / "CrackedFrame.fmu", {"output_nodes": 2})
    names = {v.name for v in read_model_description(str(path)).modelVariables}
    assert {"node1.displacement", "node2.displacement"} <= names and "node3.displacement" not in names
    with Component(path, "two", {"structure_kind": "column", "column_elements": 6}) as comp:
        assert comp.get(["node1.height_m", "node2.height_m"]) == pytest.approx([1.5, 3.0])


def test_a_rebuilt_fmu_with_other_code_is_refused_in_a_process_that_ran_the_first(
    frame_fmu_path, tmp_path, monkeypatch
):
    """pythonfmu imports a model's slave code once per process: a second build with other code
    would run the first one's code against its own variable numbering."""
    import shutil
    import zipfile

    from master.cosim import component
    from master.fmu.binary import replace_members
    from sandframe_common.errors import SetupError

    monkeypatch.setattr(component, "_LOADED_CODE", {})
    same = tmp_path / "same" / "CrackedFrame.fmu"
    same.parent.mkdir()
    shutil.copy(frame_fmu_path, same)
    other = tmp_path / "CrackedFrame.fmu"
    shutil.copy(frame_fmu_path, other)
    name = next(n for n in zipfile.ZipFile(other).namelist() if n.endswith("frame_fmu/model.py"))
    replace_members(other, {name: zipfile.ZipFile(other).read(name) + b"\n# edited\n"})
    with Component(frame_fmu_path, "first", {}):
        pass
    with Component(same, "same code, another file", {}):
        pass
    with pytest.raises(SetupError, match="another build of CrackedFrame"):
        Component(other, "rebuilt", {}).__enter__()
