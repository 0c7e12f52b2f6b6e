"""Export a scene as an SSP 1.0 package that other SSP engines can run.

The package holds SystemStructure.ssd (the components, their parameter values from the
scene, the connection soil.surface_acceleration -> frame.base_acceleration, and where the
base moves horizontally soil.surface_acceleration_x -> frame.base_acceleration_x, and a
default experiment) and the two FMUs under resources/. Only scenes whose every signal comes from
an FMU can be exported: a scene without [soil] gets its bedrock signal from our master.
"""

import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from fmpy import read_model_description

from master.fmu.build import FRAME, SOIL, ensure_fmu

from .scene import Plan, SceneError

SSD_NS = (
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
)
PARAMETER_SET = "scene"


def _value(typ: str, value) -> str:
    if typ == "Real":
        return f'<ssv:Real value="{float(value)!r}"/>'
    if typ == "Integer":
        return f'<ssv:Integer value="{int(value)}"/>'
    if typ == "Boolean":
        return f'<ssv:Boolean value="{str(bool(value)).lower()}"/>'
    return f"<ssv:String value={quoteattr(str(value))}/>"


def _parameter_set(fmu: Path, params: dict, namespace: bool = False) -> str:
    """The scene's values for one component as an SSV ParameterSet (typed by the FMU)."""
    md = read_model_description(str(fmu))
    types = {v.name: v.type for v in md.modelVariables}
    pars = "".join(
        f"<ssv:Parameter name={quoteattr(k)}>{_value(types[k], v)}</ssv:Parameter>" for k, v in params.items()
    )
    ns = ' xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"' if namespace else ""
    return (
        f'<ssv:ParameterSet{ns} version="1.0" name="{PARAMETER_SET}"><ssv:Parameters>{pars}'
        "</ssv:Parameters></ssv:ParameterSet>"
    )


def _component(name: str, fmu: Path, params: dict, connectors: list[tuple[str, str]]) -> str:
    """A component with its parameter values twice: inline (engines that take a named inline
    set, e.g. ecos --parameterSet scene) and as resources/<name>.ssv, bound by source (engines
    that read parameter sets from files: OMSimulator, libcosim)."""
    conn = "".join(f'<ssd:Connector name="{c}" kind="{k}"><ssc:Real/></ssd:Connector>' for c, k in connectors)
    return (
        f'<ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" '
        f'source="resources/{fmu.name}"><ssd:Connectors>{conn}</ssd:Connectors>'
        f"<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>{_parameter_set(fmu, params)}"
        f'</ssd:ParameterValues></ssd:ParameterBinding><ssd:ParameterBinding source="resources/{name}.ssv"/>'
        f"</ssd:ParameterBindings></ssd:Component>"
    )


def export_ssp(plan: Plan, out: Path) -> Path:
    """Write the plan as an SSP 1.0 package at ``out`` (one soil, at most one structure)."""
    if plan.soil is None:
        raise SceneError(
            "export-ssp needs a scene with [soil]: without it the bedrock signal comes from our "
            "master, not from an FMU"
        )
    if len(plan.structures) > 1:
        raise SceneError("export-ssp takes one structure: drop the [sweep]")
    soil_fmu = ensure_fmu(SOIL)
    links = [("surface_acceleration", "base_acceleration")]
    if plan.horizontal:
        links.append(("surface_acceleration_x", "base_acceleration_x"))
    parts = [_component("soil", soil_fmu, plan.soil_parameters(), [(a, "output") for a, _ in links])]
    files = [soil_fmu]
    ssv = {"soil": _parameter_set(soil_fmu, plan.soil_parameters(), namespace=True)}
    connections = ""
    if plan.structures:
        frame_fmu = ensure_fmu(FRAME)
        params = next(iter(plan.structures.values()))
        parts.append(_component("frame", frame_fmu, params, [(b, "input") for _, b in links]))
        files.append(frame_fmu)
        ssv["frame"] = _parameter_set(frame_fmu, params, namespace=True)
        connections = "".join(
            f'<ssd:Connection startElement="soil" startConnector="{a}" '
            f'endElement="frame" endConnector="{b}"/>'
            for a, b in links
        )
        connections = f"<ssd:Connections>{connections}</ssd:Connections>"
    ssd = (
        f'<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription {SSD_NS} version="1.0" '
        f"name={quoteattr(plan.name)}><ssd:System name={quoteattr(plan.name)}><ssd:Elements>{''.join(parts)}"
        f"</ssd:Elements>{connections}</ssd:System>"
        f'<ssd:DefaultExperiment startTime="0" stopTime="{plan.n_steps * plan.step_s!r}"/>'
        f"</ssd:SystemStructureDescription>\n"
    )
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        for name, text in ssv.items():
            zf.writestr(f"resources/{name}.ssv", f'<?xml version="1.0" encoding="UTF-8"?>\n{text}\n')
        for f in files:
            zf.write(f, f"resources/{f.name}")
    return out
