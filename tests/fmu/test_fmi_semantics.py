"""FMI semantics of both FMUs as a host sees them (the review's A6/A7), through fmpy."""

import os
import subprocess
import sys

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException

from master.cosim.component import Component, FmuStepError
from tests.deposits import SMALL_SOIL

SOIL = {**SMALL_SOIL, "excitation_kind": "input"}
H = 1e-3


def test_unknown_value_reference_is_fatal_not_a_crash(frame_fmu_path):
    with Component(frame_fmu_path, "frame", {}) as comp:
        with pytest.raises(FmuStepError, match=r"no variable has value reference 99999") as info:
            comp.call("getReal", 0.0, lambda: comp.fmi.getReal([99999]))
        assert info.value.status == "fatal"
    # The instance was freed after the fatal: the process goes on, and a new instance works.
    with Component(frame_fmu_path, "again", {}) as comp:
        comp.do_step(0.0, H)


def test_fixed_parameter_after_initialisation_is_refused(frame_fmu_path):
    with Component(frame_fmu_path, "frame", {}) as comp:
        with pytest.raises(FmuStepError, match=r"poisson cannot be set now: it is a fixed parameter") as info:
            comp.set({"poisson": 0.3})
        assert info.value.status == "fatal"


def test_skipped_or_repeated_communication_point_is_discarded(soil_fmu_path):
    with Component(soil_fmu_path, "soil", SOIL) as comp:
        comp.do_step(0.0, H)
        with pytest.raises(FmuStepError, match=r"doStep at t = 0.003 s .* expected the end of the last step"):
            comp.do_step(3 * H, H)  # skips [0.001, 0.003]
        with pytest.raises(FmuStepError, match=r"doStep at t = 0.0 s"):
            comp.do_step(0.0, H)  # repeats [0, 0.001]
        comp.do_step(H, H)  # the right point is still accepted


def test_discarded_step_is_rolled_back_and_can_be_retried(soil_fmu_path):
    names = ["surface_acceleration", "surface_velocity", "base_force"]
    with Component(soil_fmu_path, "ref", SOIL) as ref, Component(soil_fmu_path, "retry", SOIL) as retry:
        vr_in = ref.vr(["bedrock_acceleration_input"])
        out_ref, out_retry = [], []
        for k in range(6):
            ref.set_real(vr_in, [1.0])
            ref.do_step(k * H, H)
            out_ref.append(ref.get(names))
            if k == 3:
                retry.set_real(vr_in, [1e308])  # refused: the step is undone inside the FMU
                with pytest.raises(FmuStepError, match="bedrock_acceleration_input = 1e\\+308") as info:
                    retry.do_step(k * H, H)
                assert info.value.status == "discard"
            retry.set_real(vr_in, [1.0])
            retry.do_step(k * H, H)
            out_retry.append(retry.get(names))
    # Same deterministic arithmetic from the restored state: bit-identical outputs.
    np.testing.assert_array_equal(np.array(out_retry), np.array(out_ref))


def test_simulate_fmu_with_a_refused_parameter_raises(frame_fmu_path):
    # What fmpy.simulate_fmu shows a user with its default arguments: an exception naming the
    # fatal status of exitInitializationMode (no silent rows of zeros).
    with pytest.raises(FMICallException, match=r"fmi2ExitInitializationMode failed with status 4"):
        simulate_fmu(str(frame_fmu_path), start_values={"damping_ratio": 1.5}, stop_time=0.01)


def test_simulate_fmu_runs_the_frame_at_its_step(frame_fmu_path):
    res = simulate_fmu(str(frame_fmu_path), stop_time=0.01, output_interval=1e-3)
    assert len(res) == 11 and np.isfinite(res["node4.displacement"]).all()
    assert read_model_description(str(frame_fmu_path)).defaultExperiment.stepSize == "0.001"


def test_plain_fmpy_simulate_steps_at_one_millisecond(frame_fmu_path):
    # fmpy derives a co-simulation FMU's step from the default experiment (and doubles it while
    # there would be more than 1000 steps): the FMUs' 1 s / 1 ms experiment gives 1 ms.
    res = simulate_fmu(str(frame_fmu_path))
    assert np.allclose(np.diff(res["time"]), 1e-3) and res["time"][-1] == pytest.approx(1.0)


def test_a_value_with_printf_conversions_reaches_the_host_as_text(frame_fmu_path, tmp_path):
    # FMI's logger takes the message as a printf format: a user's '%s%s%n' in a refused
    # parameter segfaulted fmpy with debug logging, and '%d' printed stack memory. In a fresh
    # process (a crash must not take the test session with it).
    code = f"""
import sys
from fmpy import simulate_fmu
try:
    simulate_fmu({str(frame_fmu_path)!r}, stop_time=0.01, output_interval=1e-3, debug_logging=True,
                 start_values={{"storey_heights_m": "%s%s%n %d"}})
except Exception as err:
    print("refused:", type(err).__name__)
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-2000:]
    assert "refused:" in out and "'%s%s%n %d'" in out  # the value printed as the user wrote it


def test_an_unusable_cache_folder_is_said_and_the_fmu_runs_from_its_own_folder(frame_fmu_path, tmp_path):
    # SANDFRAME_CACHE under a file (cannot be created; read-only and full behave alike): the
    # code copy raised while the host instantiated the FMU, and the host died (rc 139).
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    env = {**os.environ, "SANDFRAME_CACHE": str(blocker / "cache")}
    code = f"""
from fmpy import simulate_fmu
res = simulate_fmu({str(frame_fmu_path)!r}, stop_time=0.01, output_interval=1e-3)
print("rows", len(res))
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-2000:]
    assert "rows 11" in proc.stdout
    assert (
        "cannot keep the FMU's code in" in proc.stderr
        and "running it from the FMU's own folder" in proc.stderr
    )


@pytest.mark.parametrize("t", [float("nan"), float("inf")])
def test_a_step_at_a_non_finite_time_is_discarded_and_the_next_good_one_runs(frame_fmu_path, t):
    # t = NaN passed the communication-point check (every comparison with NaN is false) and
    # then disabled it for good.
    with Component(frame_fmu_path, "frame", {}) as comp:
        with pytest.raises(
            FmuStepError, match=r"doStep at t = (nan|inf) s is not allowed: expected a finite"
        ):
            comp.do_step(t, 1e-3)
        comp.do_step(0.0, 1e-3)
        with pytest.raises(FmuStepError, match="expected the end of the last step"):
            comp.do_step(5.0, 1e-3)
