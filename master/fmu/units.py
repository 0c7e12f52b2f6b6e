"""Units the FMI way: UnitDefinitions and ``unit`` attributes added to a built FMU.

pythonfmu 0.7's ``Real`` has no unit, so each variable's unit is written in its description,
as the last ``[...]`` of it. After a build, this post-step declares those units in
modelDescription.xml (SI base-unit exponents) and sets ``unit`` on each Real whose description
names one, keeping the file valid against the FMI 2.0 schema (UnitDefinitions right after
CoSimulation). A description with several units ("[m, m/s or m/s2 by ...]") or none gets none.
"""

import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from .binary import replace_members

# unit -> SI base-unit exponents (kg, m, s, rad)
UNITS = {
    "m": {"m": 1},
    "s": {"s": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "kg": {"kg": 1},
    "kg/m3": {"kg": 1, "m": -3},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "Hz": {"s": -1},
    "1/s": {"s": -1},
    "J": {"kg": 1, "m": 2, "s": -2},
    "rad": {"rad": 1},
}
_UNIT_IN_DESCRIPTION = re.compile(r"\[([^\[\]]+)\][^\[\]]*$")


def unit_of_description(description: str | None) -> str | None:
    """The unit a description names in its last brackets, if it is one of :data:`UNITS`."""
    match = _UNIT_IN_DESCRIPTION.search(description or "")
    unit = match.group(1).strip() if match else None
    return unit if unit in UNITS else None


def add_units(fmu: Path) -> list[str]:
    """Rewrite ``fmu`` in place with units declared; returns the units used."""
    fmu = Path(fmu)
    with zipfile.ZipFile(fmu) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    used = []
    for var in root.iter("ScalarVariable"):
        real = var.find("Real")
        unit = unit_of_description(var.get("description"))
        if real is not None and unit is not None:
            real.set("unit", unit)
            if unit not in used:
                used.append(unit)
    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    if used:
        defs = ET.Element("UnitDefinitions")
        for unit in used:
            ET.SubElement(ET.SubElement(defs, "Unit", name=unit), "BaseUnit",
                          {k: str(v) for k, v in UNITS[unit].items()})  # fmt: skip
        # FMI 2.0 order: ModelExchange?, CoSimulation?, UnitDefinitions?, TypeDefinitions?, ...
        children = list(root)
        after = max(
            (i for i, c in enumerate(children) if c.tag in ("ModelExchange", "CoSimulation")), default=-1
        )
        root.insert(after + 1, defs)
    ET.indent(root, "\t")
    xml = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")
    replace_members(fmu, {"modelDescription.xml": xml})
    return used
