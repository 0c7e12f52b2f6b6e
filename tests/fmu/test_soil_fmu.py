"""The SoilDeposit FMU through fmpy against the same core run in-process."""

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from master.cosim.component import Component, FmuStepError
from soil_fmu.config import Excitation, SoilConfig, apply_preset
from soil_fmu.model import SoilModel
from tests.deposits import SMALL_SOIL, small_deposit

PARAMS = SMALL_SOIL
H = 1e-3


def core_config():
    # Built the core's way, not through the FMU's parameter table: the two must meet.
    return SoilConfig(deposit=apply_preset(small_deposit(), "dense"), excitation=Excitation())


def test_validates_clean(soil_fmu_path):
    assert validate_fmu(str(soil_fmu_path)) == []


def test_surface_acceleration_matches_core(soil_fmu_path):
    names = ["surface_acceleration", "bedrock_acceleration", "base_force"]
    with Component(soil_fmu_path, "soil", PARAMS) as comp:
        vrs = comp.vr(names)
        fmu = []
        for k in range(100):
            comp.do_step(k * H, H)
            fmu.append(comp.get_real(vrs))
    model = SoilModel(core_config())
    core = []
    for k in range(100):
        model.advance(k * H, H)
        core.append([model.surface_acceleration, model.bedrock_acceleration, model.base_force])
    # Same code, same cached deposit, same arithmetic: identical to round-off.
    np.testing.assert_allclose(np.array(fmu), np.array(core), rtol=1e-12, atol=1e-12)


def test_bad_restitution_fails_initialisation_with_message(soil_fmu_path):
    with pytest.raises(FmuStepError, match=r"restitution = 1.5 .* 0 < e_n <= 1") as info:
        with Component(soil_fmu_path, "bad", dict(PARAMS, restitution=1.5)):
            pass
    assert info.value.status == "fatal"  # the nearest status to fmi2Error that pythonfmu 0.7 can give


def test_nan_input_discards_step_with_message(soil_fmu_path):
    with Component(soil_fmu_path, "nan", dict(PARAMS, excitation_kind="input")) as comp:
        comp.set({"bedrock_acceleration_input": float("nan")})
        with pytest.raises(FmuStepError, match=r"bedrock_acceleration_input = nan at t = 0 s") as info:
            comp.do_step(0.0, H)
        assert info.value.status == "discard"


def test_probe_outputs_match_the_core_and_stay_zero_unless_asked(soil_fmu_path):
    params = {**PARAMS, "n_layers": 4, "excitation_kind": "acceleration", "amplitude": 1.0,
              "frequency_hz": 120.0, "record_probes": True}  # fmt: skip
    names = [f"probe{k}_{q}" for k in (1, 2, 3) for q in ("acceleration", "displacement")]
    with Component(soil_fmu_path, "probes", params) as comp:
        assert comp.get_integer(["probes_total"])[0] == 3
        heights = comp.get([f"probe{k}_height_m" for k in range(1, 10)])
        assert comp.get(["probe4_acceleration", "probe9_displacement"]) == [0.0, 0.0]
        fmu = []
        for k in range(50):
            comp.do_step(k * H, H)
            fmu.append(comp.get(names))
        assert comp.get(["probe4_acceleration", "probe9_displacement"]) == [0.0, 0.0]
    model = SoilModel(SoilConfig.from_parameters(params))
    assert heights == [*model.probe_height_m.tolist(), *[0.0] * 6]
    core = []
    for k in range(50):
        model.advance(k * H, H)
        core.append(
            [x for pair in zip(model.probe_acceleration, model.probe_displacement, strict=True) for x in pair]
        )
    np.testing.assert_array_equal(np.array(fmu), np.array(core))
    assert np.abs(np.array(core)).max() > 0.1  # they measure something
    with Component(soil_fmu_path, "off", {**params, "record_probes": False}) as comp:
        assert comp.get_integer(["probes_total"])[0] == 0
        comp.do_step(0.0, H)
        assert comp.get(names) == [0.0] * 6


def test_too_many_layers_for_the_probe_outputs_fails_initialisation_by_name(soil_fmu_path):
    with pytest.raises(FmuStepError, match=r"record_probes = true with n_layers = 11 .* n_layers <= 10"):
        with Component(soil_fmu_path, "many", {**PARAMS, "n_layers": 11, "record_probes": True}):
            pass


def test_the_fmu_reports_the_settled_deposit_as_the_core_measures_it(soil_fmu_path):
    from master.analysis.deposit import unpack_deposit
    from master.cosim.run import run_cosim
    from master.cosim.scene import plan_from_dict

    with Component(soil_fmu_path, "soil", PARAMS) as comp:
        packed = comp.get_string(["deposit_state"])[0]
        state = unpack_deposit(packed)
        assert "," not in packed and '"' not in packed  # CSV-safe for hosts that log Strings unquoted
        scalars = comp.get(["settled_packing_fraction", "settled_void_ratio", "settled_coordination_number"])
    core = SoilModel(core_config()).deposit_state
    assert state["packing_fraction"] == pytest.approx(core["packing_fraction"], rel=1e-12)
    assert scalars == pytest.approx(
        [core["packing_fraction"], core["void_ratio"], core["coordination_number"]]
    )
    assert state["stress_profile"]["sigma_v_kpa"] == pytest.approx(core["stress_profile"]["sigma_v_kpa"])
    # and a run carries it into its summary (master.output.rundir.summary takes result.info)
    res = run_cosim(plan_from_dict({"run": {"duration_s": 0.002, "step_s": 1e-3}, "soil": PARAMS}, name="d"))
    assert res.info["deposit"]["packing_fraction"] == pytest.approx(core["packing_fraction"], rel=1e-12)


def test_horizontal_input_drives_the_x_outputs_as_in_the_core(soil_fmu_path):
    """The live input bedrock_acceleration_x through FMI against the core given the same input; a
    two-component motion (the vertical harmonic and the horizontal input) at once."""
    params = {**PARAMS, "x_excitation_kind": "input", "n_layers": 4, "record_probes": True}
    names = ["surface_acceleration_x", "surface_displacement_x", "base_acceleration_x", "base_slip_x",
             "probe1_acceleration_x", "surface_acceleration", "fixed_grains_total"]  # fmt: skip

    def a_x(t):
        return 2.0 * np.sin(2 * np.pi * 30.0 * t)

    with Component(soil_fmu_path, "soil", params) as comp:
        assert comp.get_string(["base_contact_used"])[0] == "rough"
        vrs = comp.vr(names[:-1])
        fmu = []
        for k in range(80):
            comp.set({"bedrock_acceleration_x": a_x(k * H)})
            comp.do_step(k * H, H)
            fmu.append(comp.get_real(vrs))
        n_fixed = comp.get_integer(["fixed_grains_total"])[0]
    model = SoilModel(SoilConfig.from_parameters(params))
    core = []
    for k in range(80):
        model.advance(k * H, H, bedrock_acceleration_x=a_x(k * H))
        core.append([getattr(model, n) for n in names[:4]]
                    + [model.probe_acceleration_x[0], model.surface_acceleration])  # fmt: skip
    assert n_fixed == model.n_fixed > 0
    fmu, core = np.array(fmu), np.array(core)
    np.testing.assert_allclose(fmu, core, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fmu[:, 2], [a_x(k * H) for k in range(80)], rtol=1e-12, atol=1e-12)
    assert np.abs(fmu[:, 0]).max() > 0.5  # the surface moved sideways
