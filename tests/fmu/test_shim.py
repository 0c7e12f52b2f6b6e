"""The FMUs' Linux binary is our shim in front of pythonfmu's (master/fmu/shim.py): what it is,
what a Python host of another version is told, and the build without a C compiler.
The shim in hosts without Python: tests/fmu/test_c_host.py; in ecos: test_third_party.py."""

import shutil
import subprocess
import warnings
import zipfile

import pytest
from fmpy import simulate_fmu

from master.fmu import shim
from master.fmu.binary import is_patched
from master.fmu.build import FRAME, build_fmu
from sandframe_common.errors import SandframeWarning


def members(fmu):
    with zipfile.ZipFile(fmu) as zf:
        return {n: zf.read(n) for n in zf.namelist() if n.startswith(("binaries/linux64/", shim.CONFIG))}


@pytest.mark.skipif(shutil.which("readelf") is None, reason="readelf not installed")
def test_the_linux_binary_is_a_shim_that_links_no_python(frame_fmu_path, tmp_path):
    files = members(frame_fmu_path)
    outer = tmp_path / "outer.so"
    outer.write_bytes(files["binaries/linux64/CrackedFrame.so"])
    needed = subprocess.run(["readelf", "-d", str(outer)], capture_output=True, text=True).stdout
    assert "libpython" not in needed  # a Python host must not get a second runtime
    symbols = subprocess.run(
        ["readelf", "--dyn-syms", "-W", str(outer)], capture_output=True, text=True
    ).stdout
    exported = {line.split()[-1] for line in symbols.splitlines() if " FUNC " in line and " GLOBAL " in line}
    exported = {s for s in exported if s.startswith("fmi2")}
    assert len(exported) == 34 and "fmi2DoStep" in exported and "fmi2DeSerializeFMUstate" in exported
    assert is_patched(files["binaries/linux64/CrackedFrame_pythonfmu.so"])  # the exit fix travels
    cfg = files["resources/sandframe_python.cfg"].decode()
    assert "libpython=" in cfg and "executable=" in cfg and "version=3." in cfg


def test_a_python_host_of_another_version_is_warned_and_still_runs(frame_fmu_path, tmp_path):
    fmu = tmp_path / "CrackedFrame.fmu"
    shutil.copy(frame_fmu_path, fmu)
    with zipfile.ZipFile(frame_fmu_path) as zf:
        cfg = zf.read(shim.CONFIG).decode()
    from master.fmu.binary import replace_members

    older = [("version=3.9" if line.startswith("version=") else line) for line in cfg.splitlines()]
    replace_members(fmu, {shim.CONFIG: "\n".join(older).encode()})
    said = []
    result = simulate_fmu(
        str(fmu), stop_time=0.01, output_interval=1e-3, logger=lambda *a: said.append((a[2], a[4].decode()))
    )
    assert len(result) == 11
    notes = [msg for status, msg in said if status == 1]  # fmi2Warning
    assert any("built with Python 3.9" in m and "the host runs Python 3." in m for m in notes), said


def test_without_a_c_compiler_the_build_says_so_once_and_keeps_pythonfmus_binary(monkeypatch, tmp_path):
    monkeypatch.setattr(shim, "compiler", lambda: None)
    monkeypatch.setattr(shim, "_said", set())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = build_fmu(FRAME, tmp_path / "a" / "CrackedFrame.fmu")
        build_fmu(FRAME, tmp_path / "b" / "CrackedFrame.fmu")
    said = [str(w.message) for w in caught if issubclass(w.category, SandframeWarning)]
    assert len(said) == 1 and "no C compiler" in said[0] and "fmu-env" in said[0]
    files = members(first)
    assert set(files) == {"binaries/linux64/CrackedFrame.so"}  # pythonfmu's, no shim, no cfg
    assert is_patched(files["binaries/linux64/CrackedFrame.so"])
    assert len(simulate_fmu(str(first), stop_time=0.005, output_interval=1e-3)) == 6  # a Python host


CTYPES_HOST = r"""
import ctypes, sys
so, uri, guid = sys.argv[1:4]
said = []
P, S = ctypes.c_void_p, ctypes.c_char_p
LOGGER = ctypes.CFUNCTYPE(None, P, S, ctypes.c_int, S, S)


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocate", ctypes.c_void_p), ("free", ctypes.c_void_p),
                ("step_finished", ctypes.c_void_p), ("env", ctypes.c_void_p)]


@LOGGER
def log(env, name, status, category, message):
    said.append(message.decode())


libc = ctypes.CDLL(None)
cb = Callbacks(log, ctypes.cast(libc.calloc, P), ctypes.cast(libc.free, P), None, None)
lib = ctypes.CDLL(so)
lib.fmi2Instantiate.restype = ctypes.c_void_p
lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                ctypes.POINTER(Callbacks), ctypes.c_int, ctypes.c_int]
comp = lib.fmi2Instantiate(b"inst", 1, guid.encode(), uri.encode(), ctypes.byref(cb), 0, int(sys.argv[4]))
print("NULL" if comp is None else "INSTANCE")
print("\n".join(said))
"""


@pytest.mark.skipif(not shutil.os.path.exists("/usr/bin/python3"), reason="no second interpreter")
def test_a_python_host_of_another_interpreter_without_numpy_gets_a_message_not_a_crash(
    frame_fmu_path, tmp_path
):
    """Debian's python3 (the runtime inside its executable, no numpy) as the host, through
    ctypes, instantiating with loggingOn off as fmpy does: the shim finds Python running,
    loads nothing, and the FMU says what it lacks (pythonfmu alone would say nothing)."""
    import sys

    if subprocess.run(["/usr/bin/python3", "-c", "import numpy"], capture_output=True).returncode == 0:
        pytest.skip("/usr/bin/python3 has numpy")
    if shutil.os.path.realpath("/usr/bin/python3") == shutil.os.path.realpath(sys.executable):
        pytest.skip("/usr/bin/python3 is the interpreter that built the FMU")
    from fmpy import read_model_description

    with zipfile.ZipFile(frame_fmu_path) as zf:
        zf.extractall(tmp_path / "fmu")
    md = read_model_description(str(frame_fmu_path))
    so = tmp_path / "fmu" / "binaries" / "linux64" / "CrackedFrame.so"
    uri = (tmp_path / "fmu" / "resources").as_uri()
    proc = subprocess.run(
        ["/usr/bin/python3", "-c", CTYPES_HOST, str(so), uri, md.guid, "0"],
        capture_output=True, text=True, env={}, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr  # the host lives on
    assert proc.stdout.startswith("NULL"), proc.stdout
    assert "this FMU needs numpy" in proc.stdout and "/usr/bin/python3" in proc.stdout
    assert "Python 3." in proc.stdout
