"""A fix, applied at build time, for pythonfmu 0.7's Linux binary aborting its host at exit.

pythonfmu's C++ wrapper keeps the interpreter guard in a global ``std::shared_ptr<PyState>
pyState`` and also resets it from a function marked ``__attribute__((destructor))``
(``finalizePythonInterpreter``). At exit (or at an unloading dlclose) glibc runs the global's
static destructor first (a ``__cxa_atexit`` handler) and the destructor function second, from
``.fini_array``. The second release works on the already destroyed shared_ptr: it decrements a
count inside the freed 128-byte control block and, when that reads as 1, frees it again.
valgrind shows it on a pythonfmu FMU with nothing of ours in it::

    Invalid read of size 4 at finalizePythonInterpreter (in .../binaries/linux64/Mini.so)
    Address ... is 8 bytes inside a block of size 128 free'd ... by __run_exit_handlers
    Block was alloc'd at ... pythonfmu::createInstance

Whether the host then dies depends on what the freed chunk holds by then (glibc's random
tcache key sits at that offset): "corrupted double-linked list" and exit 134 in 3 to 7 of 8
``fmpy simulate`` runs of our soil FMU, fewer with a small FMU.

The static destructor alone tears the state down correctly (it releases the last reference,
which joins pythonfmu's interpreter thread, and that thread finalises an interpreter it
started), so the fix is to make ``finalizePythonInterpreter`` return at once. The Windows
binary is left alone: there DllMain runs before the static destructors, in the safe order.
"""

import shutil
import struct
import tempfile
import time
import zipfile
from pathlib import Path

from sandframe_common.errors import ConfigError

SYMBOL = b"finalizePythonInterpreter"
ENDBR64 = b"\xf3\x0f\x1e\xfa"
RET = b"\xc3"


def replace_members(fmu: Path, members: dict[str, bytes], add: dict[str, bytes] | None = None) -> None:
    """Rewrite the zip ``fmu`` in place with some members' bytes replaced and others added
    (atomically; an added member already there is replaced)."""
    fmu = Path(fmu)
    add = dict(add or {})
    with tempfile.TemporaryDirectory(dir=fmu.parent) as tmp:
        out = Path(tmp) / fmu.name
        with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                data = add.pop(item.filename, None)
                dst.writestr(
                    item, data if data is not None else members.get(item.filename, src.read(item.filename))
                )
            for name, data in add.items():
                info = zipfile.ZipInfo(name, date_time=time.localtime()[:6])
                info.external_attr = 0o755 << 16 if name.endswith(".so") else 0o644 << 16
                info.compress_type = zipfile.ZIP_DEFLATED
                dst.writestr(info, data)
        shutil.move(out, fmu)


def symbol_file_offset(elf: bytes, name: bytes) -> int:
    """File offset of the code of dynamic symbol ``name`` in a little-endian ELF64 image."""
    if elf[:4] != b"\x7fELF" or elf[4] != 2 or elf[5] != 1:
        raise ConfigError("not a little-endian ELF64 file")
    (e_phoff, e_shoff) = struct.unpack_from("<QQ", elf, 0x20)
    (e_phentsize, e_phnum, e_shentsize, e_shnum) = struct.unpack_from("<HHHH", elf, 0x36)
    sections = [struct.unpack_from("<IIQQQQIIQQ", elf, e_shoff + i * e_shentsize) for i in range(e_shnum)]
    dynsym = next((s for s in sections if s[1] == 11), None)  # SHT_DYNSYM
    if dynsym is None:
        raise ConfigError("no dynamic symbol table")
    strtab = sections[dynsym[6]]  # sh_link: its string table
    value = None
    for off in range(dynsym[4], dynsym[4] + dynsym[5], 24):
        st_name, _info, _other, shndx, st_value, _size = struct.unpack_from("<IBBHQQ", elf, off)
        start = strtab[4] + st_name
        if shndx != 0 and elf[start : elf.index(b"\0", start)] == name:
            value = st_value
            break
    if value is None:
        raise ConfigError(f"no defined symbol {name.decode()}")
    for i in range(e_phnum):
        p_type, _flags, p_offset, p_vaddr, _paddr, p_filesz = struct.unpack_from(
            "<IIQQQQ", elf, e_phoff + i * e_phentsize
        )
        if p_type == 1 and p_vaddr <= value < p_vaddr + p_filesz:  # PT_LOAD
            return value - p_vaddr + p_offset
    raise ConfigError(f"symbol {name.decode()} lies in no loaded segment")


def patch_exit_fault(elf: bytes) -> bytes:
    """``elf`` with ``finalizePythonInterpreter`` returning at once (idempotent).

    Refuses, rather than guesses, when the function does not start as pythonfmu 0.7's does.
    """
    offset = symbol_file_offset(elf, SYMBOL)
    head = elf[offset : offset + 5]
    if head == ENDBR64 + RET:
        return elf  # already patched
    if head[:4] != ENDBR64:
        raise ConfigError(
            f"{SYMBOL.decode()} starts with {head.hex()}, not pythonfmu 0.7's endbr64: "
            "this pythonfmu binary is not the one the exit fix was written for"
        )
    return elf[: offset + 4] + RET + elf[offset + 5 :]


def is_patched(elf: bytes) -> bool:
    """Whether a pythonfmu binary already carries the exit fix."""
    offset = symbol_file_offset(elf, SYMBOL)
    return elf[offset : offset + 5] == ENDBR64 + RET


def fix_exit_fault(fmu: Path) -> list[str]:
    """Patch every Linux binary in ``fmu``; returns the members patched."""
    with zipfile.ZipFile(fmu) as zf:
        names = [n for n in zf.namelist() if n.startswith("binaries/linux64/") and n.endswith(".so")]
        patched = {n: patch_exit_fault(zf.read(n)) for n in names}
    replace_members(fmu, patched)
    return names
