"""The whole FMU state through fmpy: get/set, restore many times, serialise into another process."""

import json
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from master.cosim.component import Component, FmuStepError
from tests.deposits import SMALL_SOIL

SOIL = SMALL_SOIL
SOIL_OUT = [
    "surface_acceleration",
    "surface_velocity",
    "surface_displacement",
    "base_force",
    "bedrock_velocity",
]
FRAME_OUT = ["node4.displacement", "node4.velocity", "node4.acceleration", "base_reaction_force"]
H = 1e-3
ROOT = Path(__file__).resolve().parents[2]


def steps(comp, k0, n, names, inputs=None):
    out = []
    for k in range(k0, k0 + n):
        if inputs:
            comp.set_real(comp.vr(list(inputs)), [inputs[n_](k) for n_ in inputs])
        comp.do_step(k * H, H)
        out.append(comp.get(names))
    return np.array(out)


@pytest.mark.parametrize("which", ["soil", "frame"])
def test_get_step_set_step_again_is_bit_identical_three_times(which, soil_fmu_path, frame_fmu_path):
    path, params, names = (
        (soil_fmu_path, SOIL, SOIL_OUT) if which == "soil" else (frame_fmu_path, {}, FRAME_OUT)
    )
    inputs = None if which == "soil" else {"base_acceleration": lambda k: 3.0 * np.sin(0.3 * k)}
    with Component(path, which, params) as comp:
        fmu = comp.fmi
        steps(comp, 0, 20, names, inputs)  # shaken for a while: contacts, spins, lists
        state = fmu.getFMUstate()
        first = steps(comp, 20, 30, names, inputs)
        for _ in range(3):
            fmu.setFMUstate(state)
            again = steps(comp, 20, 30, names, inputs)
            np.testing.assert_array_equal(again, first)  # bit-identical, not merely close
        fmu.freeFMUstate(state)


def test_serialized_soil_state_continues_in_another_process(soil_fmu_path, tmp_path):
    with Component(soil_fmu_path, "soil", SOIL) as comp:
        fmu = comp.fmi
        steps(comp, 0, 15, SOIL_OUT)
        state = fmu.getFMUstate()
        blob = fmu.serializeFMUstate(state)
        fmu.freeFMUstate(state)
        expected = steps(comp, 15, 25, SOIL_OUT)
    (tmp_path / "state.bin").write_bytes(bytes(blob))
    code = f"""
import json, sys
import numpy as np
sys.path.insert(0, {str(ROOT)!r})
from master.cosim.component import Component
from tests.fmu.test_fmu_state import SOIL, SOIL_OUT, steps
with Component({str(soil_fmu_path)!r}, "other", SOIL) as comp:
    fmu = comp.fmi
    state = fmu.deSerializeFMUstate(open({str(tmp_path / "state.bin")!r}, "rb").read())
    fmu.setFMUstate(state)
    fmu.freeFMUstate(state)
    print(json.dumps(steps(comp, 15, 25, SOIL_OUT).tolist()))
sys.stdout.flush()
import os; os._exit(0)
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr
    other = np.array(json.loads(proc.stdout.strip().splitlines()[-1]))
    np.testing.assert_array_equal(other, expected)


def test_corrupt_serialized_state_is_refused(frame_fmu_path):
    with Component(frame_fmu_path, "frame", {}) as comp:
        fmu = comp.fmi
        state = fmu.deSerializeFMUstate(b"not an npz archive")
        with pytest.raises(Exception, match="status 4"):
            fmu.setFMUstate(state)
    assert comp.unzip_directory is None


def test_thousand_get_free_cycles_do_not_grow_memory(soil_fmu_path):
    with Component(soil_fmu_path, "soil", SOIL) as comp:
        fmu = comp.fmi
        steps(comp, 0, 5, SOIL_OUT)
        for _ in range(50):  # warm: allocator pools, caches
            fmu.freeFMUstate(fmu.getFMUstate())
        tracemalloc.start()
        before = tracemalloc.get_traced_memory()[0]
        for _ in range(1000):
            fmu.freeFMUstate(fmu.getFMUstate())
        grown = tracemalloc.get_traced_memory()[0] - before
        tracemalloc.stop()
    # One state of this deposit is ~60 kB; a leak of one per cycle would be ~60 MB.
    assert grown < 1e6, f"{grown / 1e6:.1f} MB grown over 1000 cycles"


def test_model_description_advertises_the_state(soil_fmu_path, frame_fmu_path):
    from fmpy import read_model_description

    for path in (soil_fmu_path, frame_fmu_path):
        cs = read_model_description(str(path)).coSimulation
        assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate


@pytest.mark.parametrize(
    ("other", "message"),
    [
        ({"n_grains": 200}, "state of 240 grains is not allowed: this deposit has 200"),
        # Same grain count, another packing: the state names its deposit (it once did not,
        # and a fork onto another seed ran on and then failed as 'unstable')
        ({"seed": 2}, r"state of deposit \w+ is not allowed: this is deposit \w+ \(same grain count"),
    ],
)
def test_state_of_another_deposit_is_refused(soil_fmu_path, other, message):
    with (
        Component(soil_fmu_path, "a", SOIL) as a,
        Component(soil_fmu_path, "b", {**SOIL, **other}) as b,
    ):
        with pytest.raises(FmuStepError, match=message):
            b.set_state_bytes(a.state_bytes())
