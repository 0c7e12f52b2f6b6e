"""Our FMUs in a host that is not Python: a small C program using dlopen (tests/fmu/c_host).

It runs with an empty environment (``env -i``: no LD_PRELOAD, PYTHONHOME or PYTHONPATH, no
HOME), as a tool started from a desktop or a scheduler would: the FMU's binary is our shim
(master/fmu/shim.py), which loads the Python the FMU was built with. pythonfmu's own binary,
which the shim forwards to, cannot even be loaded there (checked below).
"""

import math
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description

from frame_fmu.config import FrameConfig, Storey, StructureConfig
from frame_fmu.model import FrameModel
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


def run_host(host, fmu, tmp_path, env, n_inst, params, cfg=None, inputs=("base_acceleration",),
             outputs=("node4.displacement",)):  # fmt: skip
    """Run the frame FMU in the C host; ``cfg`` replaces resources/sandframe_python.cfg."""
    md, so, uri = unpack(fmu, tmp_path / "fmu")
    if cfg is not None:
        (tmp_path / "fmu" / "resources" / "sandframe_python.cfg").write_text(cfg)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    args = [
        str(host),
        str(so),
        uri,
        md.guid,
        str(N),
        repr(H),
        ",".join(str(vr[name]) for name in inputs),
        "harmonic",
        ",".join(str(vr[name]) for name in outputs),
        str(n_inst),
    ]
    for k, inst in enumerate(params):
        if k:
            args.append("--inst")
        args += [f"s:{vr[name]}:{value}" for name, value in inst.items()]
    return subprocess.run(args, capture_output=True, text=True, env=env, timeout=300)


def core(ratio, sway=False):
    """The core's top response to the host's inputs: the axial displacement, or (``sway``) the
    axial and sway displacements and the base shear under both components."""
    storeys = tuple(Storey(floor_mass_kg=m, crack_depth_ratio=ratio) for m in (95e3, 90e3, 90e3, 90e3))
    model = FrameModel(StructureConfig(frame=FrameConfig(storeys=storeys)))
    out = []
    for k in range(N):
        a = 6.3 * math.sin(2 * math.pi * 20 * (k + 0.5) * H)
        a_x = 2.1 * math.sin(2 * math.pi * 3 * (k + 0.5) * H) if sway else 0.0
        model.advance(k * H, H, a, a_x)
        out.append((model.displacement_m[-1], model.displacement_x_m[-1], model.base_shear_n)
                   if sway else model.displacement_m[-1])  # fmt: skip
    return np.array(out)


def test_two_instances_in_a_c_host_match_the_core(host, frame_fmu_path, tmp_path):
    # An empty environment: no Python set-up at all, and the project on no path of the
    # process (the FMU runs the packages it carries).
    proc = run_host(host, frame_fmu_path, tmp_path, {}, 2, [{}, {"storey_crack_depth_ratios": "0.6"}])
    assert proc.returncode == 0, proc.stderr
    data = np.loadtxt(proc.stdout.splitlines(), delimiter=",")
    assert data.shape == (N, 3)
    # Same code and inputs (C's sin and Python's math.sin are the same libm): round-off only.
    np.testing.assert_allclose(data[:, 1], core(0.0), rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(data[:, 2], core(0.6), rtol=1e-12, atol=1e-18)
    assert not np.allclose(data[:, 1], data[:, 2])  # the two instances kept their own parameters


def test_both_components_in_a_c_host_match_the_core(host, frame_fmu_path, tmp_path):
    # The horizontal input and the sway outputs through plain C: the vertical and horizontal
    # base accelerations in, the top's axial and sway displacements and the base shear out.
    proc = run_host(
        host, frame_fmu_path, tmp_path, {}, 1, [{"storey_crack_depth_ratios": "0.6"}],
        inputs=("base_acceleration", "base_acceleration_x"),
        outputs=("node4.displacement", "node4.displacement_x", "base_shear_force"),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    data = np.loadtxt(proc.stdout.splitlines(), delimiter=",")
    np.testing.assert_allclose(data[:, 1:], core(0.6, sway=True), rtol=1e-12, atol=1e-18)
    assert np.abs(data[:, 2]).max() > 1e-3  # it swayed (millimetres at 0.2 g, 3 Hz)


def test_pythonfmus_own_binary_cannot_even_load_there(host, frame_fmu_path, tmp_path):
    """Why the shim exists: the binary it forwards to, given to the same host directly."""
    md, so, uri = unpack(frame_fmu_path, tmp_path / "fmu")
    inner = so.with_name(f"{md.coSimulation.modelIdentifier}_pythonfmu.so")
    args = [str(host), str(inner), uri, md.guid, "1", "0.001", "22", "none", "32", "1"]
    proc = subprocess.run(args, capture_output=True, text=True, env={}, timeout=60)
    assert proc.returncode == 1 and "undefined symbol" in proc.stderr, proc.stderr


def test_a_missing_python_is_a_fatal_message_naming_it_not_a_crash(host, frame_fmu_path, tmp_path):
    env = {"SANDFRAME_LIBPYTHON": str(tmp_path / "no" / "libpython3.so")}
    proc = run_host(host, frame_fmu_path, tmp_path, env, 1, [{}])
    assert proc.returncode == 1  # the host's own "returned NULL" exit, not a signal
    assert "|4|" in proc.stderr  # fmi2Fatal, through the host's logger
    assert str(tmp_path / "no" / "libpython3.so") in proc.stderr and "SANDFRAME_LIBPYTHON" in proc.stderr
    assert "fmi2Instantiate returned NULL" in proc.stderr


ELSEWHERE = "version=3.11\nexecutable=/nowhere/venv/bin/python\nlibpython=/nowhere/lib/libpython3.11.so.1.0\n"


def test_where_the_building_python_is_not_the_python3_on_path_runs_it(host, frame_fmu_path, tmp_path):
    """A receiver's machine: the FMU names a Python that is not there; an activated venv with
    numpy and scipy (here: the one running the tests) is on PATH, nothing else is set."""
    proc = run_host(
        host, frame_fmu_path, tmp_path, {"PATH": str(Path(sys.executable).parent)}, 1, [{}], ELSEWHERE
    )
    assert proc.returncode == 0, proc.stderr
    data = np.loadtxt(proc.stdout.splitlines(), delimiter=",")
    np.testing.assert_allclose(data[:, 1], core(0.0), rtol=1e-12, atol=1e-18)


def test_with_no_python_anywhere_the_message_lists_what_was_tried(host, frame_fmu_path, tmp_path):
    cfg = ELSEWHERE.replace("3.11", "3.99")  # no libpython3.99 on the loader's path either
    proc = run_host(host, frame_fmu_path, tmp_path, {"PATH": str(tmp_path / "empty")}, 1, [{}], cfg)
    assert proc.returncode == 1 and "|4|" in proc.stderr
    for tried in ("/nowhere/lib/libpython3.99.so.1.0", "libpython3.99.so.1.0", "SANDFRAME_LIBPYTHON"):
        assert tried in proc.stderr, proc.stderr


@pytest.mark.skipif(not Path("/usr/bin/python3").exists(), reason="no second interpreter (/usr/bin/python3)")
def test_another_python_without_the_packages_is_told_what_to_install(host, frame_fmu_path, tmp_path):
    """The same host told to use another interpreter (Debian's, without numpy): a message that
    names it, what it lacks and the command, from the FMU's own check (sandframe_bootstrap)."""
    probe = subprocess.run(["/usr/bin/python3", "-c", "import numpy"], capture_output=True)
    lib = Path("/usr/lib/x86_64-linux-gnu/libpython3.11.so.1.0")
    if probe.returncode == 0 or not lib.exists():
        pytest.skip("/usr/bin/python3 has numpy, or no shared libpython")
    env = {"SANDFRAME_LIBPYTHON": str(lib), "SANDFRAME_PYTHON": "/usr/bin/python3"}
    proc = run_host(host, frame_fmu_path, tmp_path, env, 1, [{}])
    assert proc.returncode == 1
    assert "this FMU needs numpy" in proc.stderr and "/usr/bin/python3 -m pip install numpy>=" in proc.stderr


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
    proc = subprocess.run(args, capture_output=True, text=True, env={}, timeout=600)
    assert proc.returncode == 0, proc.stderr
    data = np.loadtxt(proc.stdout.splitlines(), delimiter=",")
    model = SoilModel(SoilConfig.from_parameters(params))
    ref = []
    for k in range(n):
        model.advance(k * H, H)
        ref.append(model.surface_acceleration)
    # The FMU's own copy of the same code on the same cached deposit: round-off only.
    np.testing.assert_allclose(data[:, 1], ref, rtol=1e-9, atol=1e-9 * np.max(np.abs(ref)))


PYENV = Path.home() / ".pyenv" / "versions"


def other_python(version: str):
    """(libpython, executable) of pyenv's Python ``version`` (e.g. '3.6'), or None."""
    for root in sorted(PYENV.glob(f"{version}.*")):
        libs = sorted((root / "lib").glob(f"libpython{version}*.so.1.0"))
        exe = root / "bin" / f"python{version}"
        if libs and exe.exists():
            return libs[0], exe
    return None


@pytest.mark.parametrize(
    ("version", "said"),
    [
        # 3.6 read the bootstrap's annotations and failed with "'type' object is not subscriptable"
        ("3.6", "this FMU was built with Python 3.{minor}, and its code needs Python 3.{minor} or later"),
        # 3.12 without numpy said only that numpy was missing
        ("3.12", "(this FMU was built with Python 3.{minor}; the host runs Python 3.12, whose own "
                 "packages it needs)"),
    ],
)  # fmt: skip
def test_a_python_of_another_version_is_told_so(version, said, host, frame_fmu_path, tmp_path):
    found = other_python(version)
    if found is None or version == f"{sys.version_info.major}.{sys.version_info.minor}":
        pytest.skip(f"no shared Python {version} here (pyenv)")
    probe = subprocess.run([str(found[1]), "-c", "import numpy"], capture_output=True)
    if probe.returncode == 0:
        pytest.skip(f"Python {version} here has numpy")
    env = {"SANDFRAME_LIBPYTHON": str(found[0]), "SANDFRAME_PYTHON": str(found[1])}
    proc = run_host(host, frame_fmu_path, tmp_path, env, 1, [{}])
    assert proc.returncode == 1
    assert said.format(minor=sys.version_info.minor) in proc.stderr, proc.stderr[-2000:]
    assert "not subscriptable" not in proc.stderr


def test_a_python_whose_executable_is_gone_is_not_told_to_pip_install_into_it(host, frame_fmu_path, tmp_path):
    found = other_python("3.12") if sys.version_info[:2] != (3, 12) else other_python("3.13")
    if found is None:
        pytest.skip("no other shared Python here (pyenv)")
    if subprocess.run([str(found[1]), "-c", "import numpy"], capture_output=True).returncode == 0:
        pytest.skip("that Python has numpy")
    gone = tmp_path / "venv-removed" / "bin" / "python3"
    env = {"SANDFRAME_LIBPYTHON": str(found[0]), "SANDFRAME_PYTHON": str(gone)}
    proc = run_host(host, frame_fmu_path, tmp_path, env, 1, [{}])
    assert proc.returncode == 1
    assert f"the Python that built the FMU ({gone}) is gone" in proc.stderr, proc.stderr[-2000:]
    assert f"`{gone} -m pip" not in proc.stderr
