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
