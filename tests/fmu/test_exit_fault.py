"""Hosts exit cleanly after using our FMUs (review A6): pythonfmu 0.7's exit double free, fixed.

See master/fmu/binary.py for the fault. Unfixed, ``fmpy simulate SoilDeposit.fmu`` aborted
with "corrupted double-linked list" (exit 134) in 3 to 7 of every 8 runs on this machine.
"""

import csv
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import pythonfmu

from master.fmu.binary import SYMBOL, is_patched, patch_exit_fault, symbol_file_offset
from tests.deposits import fmpy_start_values

SHIPPED = Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so"
SMALL_DEPOSIT = fmpy_start_values()


def _binary(fmu: Path, name: str) -> bytes:
    with zipfile.ZipFile(fmu) as zf:
        return zf.read(f"binaries/linux64/{name}_pythonfmu.so")  # behind our shim (shim.py)


@pytest.mark.parametrize("name", ["SoilDeposit", "CrackedFrame"])
def test_our_binary_is_pythonfmus_with_one_byte_changed(name, soil_fmu_path, frame_fmu_path):
    fmu = soil_fmu_path if name == "SoilDeposit" else frame_fmu_path
    ours, shipped = _binary(fmu, name), SHIPPED.read_bytes()
    assert len(ours) == len(shipped)
    changed = [i for i in range(len(ours)) if ours[i] != shipped[i]] if ours != shipped else []
    offset = symbol_file_offset(shipped, SYMBOL)
    assert changed == [offset + 4]  # after endbr64: ret
    assert ours[offset + 4] == 0xC3 and is_patched(ours) and not is_patched(shipped)


def test_the_patch_is_idempotent_and_refuses_a_binary_it_does_not_know():
    shipped = SHIPPED.read_bytes()
    once = patch_exit_fault(shipped)
    assert patch_exit_fault(once) == once
    offset = symbol_file_offset(shipped, SYMBOL)
    other = shipped[:offset] + b"\x55" + shipped[offset + 1 :]  # a function without endbr64
    with pytest.raises(ValueError, match="not the one the exit fix was written for"):
        patch_exit_fault(other)
    with pytest.raises(ValueError, match="ELF64"):
        symbol_file_offset(b"MZ" + bytes(100), SYMBOL)


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_fmpy_command_line_exits_cleanly_ten_times(soil_fmu_path, tmp_path):
    """The review's reproduction: fmpy's own command line, in a fresh process, ten times."""
    fmpy_cli = [sys.executable, "-c", "import sys; from fmpy.cli import main; sys.exit(main())"]
    for run in range(10):
        out = tmp_path / f"run{run}.csv"
        proc = subprocess.run(
            [
                *fmpy_cli,
                "simulate",
                str(soil_fmu_path),
                "--stop-time",
                "0.02",
                "--output-file",
                str(out),
                "--start-values",
                *SMALL_DEPOSIT,
            ],
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert proc.returncode == 0, f"run {run}: exit {proc.returncode}\n{proc.stderr[-2000:]}"
        rows = list(csv.reader(out.read_text().splitlines()))
        values = np.array(rows[1:], dtype=float)
        assert len(values) == 21 and np.isfinite(values).all()
