"""Our FMUs in a host that is not Python: a small C program using dlopen (tests/fmu/c_host).

It needs the environment `sandframe fmu-env` prints (libpython preloaded, PYTHONHOME,
PYTHONPATH); without it the pythonfmu binary cannot resolve Python's symbols.
"""

import math
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description

from frame_fmu.config import FrameConfig, Storey, StructureConfig
from frame_fmu.model import FrameModel
from master.fmu.env import environment
from tests.deposits import SMALL_SOIL

HOST_SRC = Path(__file__).parent / "c_host" / "host.c"
N, H = 300, 1e-3

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    exe = tmp_path_factory.mktemp("host") / "host"
    include = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(
        [
            "gcc",
            "-O1",
            "-std=c11",
            "-D_DEFAULT_SOURCE",
            f"-I{include}",
            str(HOST_SRC),
            "-o",
            str(exe),
            "-ldl",
            "-lm",
        ],
        check=True,
    )
    return exe


def unpack(fmu, where):
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(where)
    md = read_model_description(str(fmu))
    so = Path(where) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    return md, so, (Path(where) / "resources").as_uri()


def run_host(host, fmu, tmp_path, env, n_inst, params):
    md, so, uri = unpack(fmu, tmp_path / "fmu")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    args = [
        str(host),
        str(so),
        uri,
        md.guid,
        str(N),
        repr(H),
        str(vr["base_acceleration"]),
        "harmonic",
        str(vr["node4.displacement"]),
        str(n_inst),
    ]
    for k, inst in enumerate(params):
        if k:
            args.append("--inst")
        args += [f"s:{vr[name]}:{value}" for name, value in inst.items()]
    return subprocess.run(args, capture_output=True, text=True, env=env, timeout=300)


def core(ratio):
    storeys = tuple(Storey(floor_mass_kg=m, crack_depth_ratio=ratio) for m in (95e3, 90e3, 90e3, 90e3))
    model = FrameModel(StructureConfig(frame=FrameConfig(storeys=storeys)))
    out = []
    for k in range(N):
        model.advance(k * H, H, 6.3 * math.sin(2 * math.pi * 20 * (k + 0.5) * H))
        out.append(model.displacement_m[-1])
    return np.array(out)


def test_two_instances_in_a_c_host_match_the_core(host, frame_fmu_path, tmp_path):
    env = {**os.environ, **environment()}
    # The project is on no path of this process: the FMU runs the packages it carries.
    root = str(Path(__file__).resolve().parents[2])
    assert root not in env["PYTHONPATH"].split(os.pathsep)
    proc = run_host(host, frame_fmu_path, tmp_path, env, 2, [{}, {"storey_crack_depth_ratios": "0.6"}])
    assert proc.returncode == 0, proc.stderr
    data = np.loadtxt(proc.stdout.splitlines(), delimiter=",")
    assert data.shape == (N, 3)
    # Same code and inputs (C's sin and Python's math.sin are the same libm): round-off only.
    np.testing.assert_allclose(data[:, 1], core(0.0), rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(data[:, 2], core(0.6), rtol=1e-12, atol=1e-18)
    assert not np.allclose(data[:, 1], data[:, 2])  # the two instances kept their own parameters


def test_without_the_environment_the_binary_cannot_start(host, frame_fmu_path, tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")}
    proc = run_host(host, frame_fmu_path, tmp_path, env, 1, [{}])
    assert proc.returncode != 0


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_the_soil_fmu_runs_in_a_c_host_without_the_project(host, soil_fmu_path, tmp_path):
    from soil_fmu.config import SoilConfig
    from soil_fmu.model import SoilModel

    params = {**SMALL_SOIL, "amplitude": 1e-4}
    md, so, uri = unpack(soil_fmu_path, tmp_path / "soil")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    kinds = {"real": "r", "integer": "i"}
    types = {v.name: v.type.lower() for v in md.modelVariables}
    n = 50
    args = [str(host), str(so), uri, md.guid, str(n), repr(H), str(vr["bedrock_acceleration_input"]), "none",
            str(vr["surface_acceleration"]), "1"]  # fmt: skip
    args += [f"{kinds[types[k]]}:{vr[k]}:{v!r}" for k, v in params.items()]
    env = {**os.environ, **environment()}
    assert str(Path(__file__).resolve().parents[2]) not in env["PYTHONPATH"].split(os.pathsep)
    proc = subprocess.run(args, capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    data = np.loadtxt(proc.stdout.splitlines(), delimiter=",")
    model = SoilModel(SoilConfig.from_parameters(params))
    ref = []
    for k in range(n):
        model.advance(k * H, H)
        ref.append(model.surface_acceleration)
    # The FMU's own copy of the same code on the same cached deposit: round-off only.
    np.testing.assert_allclose(data[:, 1], ref, rtol=1e-9, atol=1e-9 * np.max(np.abs(ref)))
