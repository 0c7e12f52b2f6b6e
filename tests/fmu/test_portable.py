"""The FMUs on a machine that has never seen this repository: a fresh virtual environment with
only fmpy, numpy, scipy and numba (no sandframe) simulates both and gets our master's outputs.
Slow (it creates and fills a virtual environment): run by `pytest -m slow` and in CI."""

import json
import os
import subprocess
import sys
from importlib.metadata import version

import numpy as np
import pytest

from master.cosim.component import Component
from tests.deposits import SMALL_SOIL

pytestmark = pytest.mark.slow

# Peak bedrock acceleration 1.6 m/s2 < g: no grain leaves the deposit (after lift-off the
# response is chaotic and round-off comparisons mean nothing; see test_third_party.py).
SOIL = {**SMALL_SOIL, "amplitude": 1e-4}
H, N = 1e-3, 50


@pytest.fixture(scope="module")
def bare_python(tmp_path_factory):
    venv = tmp_path_factory.mktemp("bare") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    pins = [f"{d}=={version(d)}" for d in ("fmpy", "numpy", "scipy", "numba")]
    subprocess.run([str(py), "-m", "pip", "install", "-q", *pins], check=True, timeout=900)
    probe = subprocess.run([str(py), "-c", "import soil_fmu"], capture_output=True, cwd=venv)
    assert probe.returncode != 0  # the project is not there
    return py


def run_bare(py, code, cwd):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    proc = subprocess.run(
        [str(py), "-c", code], capture_output=True, text=True, cwd=cwd, env=env, timeout=600
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_both_fmus_run_where_the_project_is_not_installed(
    bare_python, soil_fmu_path, frame_fmu_path, tmp_path
):
    a_in = [2.0 * np.sin(0.4 * k) for k in range(N)]
    code = f"""
import json, os, sys
import numpy as np
from fmpy import simulate_fmu
soil = simulate_fmu({str(soil_fmu_path)!r}, start_values={SOIL!r}, stop_time={N * H}, output_interval={H},
                    output=["surface_acceleration", "base_force"])
rows = [(k * {H}, a) for k, a in enumerate({a_in!r} + [0.0])]
sig = np.array(rows, dtype=[("time", float), ("base_acceleration", float)])
frame = simulate_fmu({str(frame_fmu_path)!r}, stop_time={N * H}, output_interval={H}, input=sig,
                     output=["node4.displacement"])
print(json.dumps({{"surface": soil["surface_acceleration"].tolist(), "force": soil["base_force"].tolist(),
                  "top": frame["node4.displacement"].tolist()}}))
sys.stdout.flush(); os._exit(0)
"""
    theirs = run_bare(bare_python, code, tmp_path)
    with Component(soil_fmu_path, "soil", SOIL) as soil, Component(frame_fmu_path, "frame", {}) as frame:
        surface, top = [soil.get(["surface_acceleration"])[0]], [0.0]
        for k in range(N):
            soil.do_step(k * H, H)
            surface.append(soil.get(["surface_acceleration"])[0])
            frame.set({"base_acceleration": a_in[k]})
            frame.do_step(k * H, H)
            top.append(frame.get(["node4.displacement"])[0])
    # Same code (the FMU's own copy), same deposit; fmpy's clock may differ from k h by an ulp,
    # which the granular contacts amplify (1e-5 of the peak: see tests/fmu/test_third_party.py).
    s_ours, s_theirs = np.array(surface), np.array(theirs["surface"])[: len(surface)]
    np.testing.assert_allclose(s_theirs, s_ours, rtol=0, atol=1e-5 * np.max(np.abs(s_ours)))
    np.testing.assert_allclose(np.array(theirs["top"])[: len(top)], top, rtol=1e-9, atol=1e-15)
    assert np.max(np.abs(top)) > 0


def test_requirements_list_only_public_packages(soil_fmu_path, frame_fmu_path):
    import zipfile

    for path in (soil_fmu_path, frame_fmu_path):
        req = zipfile.ZipFile(path).read("resources/requirements.txt").decode()
        names = {line.split(">=")[0].strip() for line in req.splitlines() if line.strip()}
        assert names <= {"numpy", "scipy", "numba"} and "sandframe" not in req
