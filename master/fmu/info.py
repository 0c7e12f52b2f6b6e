"""``sandframe info``: an FMU's variables, start values and units, read from its modelDescription."""

import zipfile
from pathlib import Path

from fmpy import read_model_description

from sandframe_common.errors import ConfigError

CAUSALITY_ORDER = {"parameter": 0, "input": 1, "output": 2, "local": 3}


def describe(path: Path) -> tuple[str, list[tuple[str, str, str, str, str, str]]]:
    """(header text, rows of (causality, name, type, unit, start, description)) of an FMU,
    parameters first; a path that is not a readable FMU is refused naming it."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"info: {str(path)!r} is not a file; expected an .fmu")
    if not zipfile.is_zipfile(path):
        raise ConfigError(f"info: {str(path)!r} is not an FMU (an FMU is a zip archive)")
    try:
        md = read_model_description(str(path))
    except Exception as err:  # noqa: BLE001 - fmpy raises plain exceptions for bad archives
        raise ConfigError(f"info: {str(path)!r} has no readable modelDescription.xml: {err}") from None
    header = f"{md.modelName}  (FMI {md.fmiVersion}, {md.generationTool})"
    if md.description:
        header += "\n" + md.description
    rows = [
        (
            v.causality,
            v.name,
            v.type,
            v.unit or "",
            "" if v.start is None else str(v.start),
            v.description or "",
        )
        for v in md.modelVariables
    ]
    rows.sort(key=lambda r: CAUSALITY_ORDER.get(r[0], 9))
    return header, rows
