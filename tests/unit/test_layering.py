"""The layering the project promises, read from every module's imports (top level, inside
functions, absolute and relative):

    {sandframe, master.cli} -> master.api -> master.studies -> {master.cosim, master.output}
        -> {master.fmu, master.analysis} -> {soil_fmu, frame_fmu} -> sandframe_common

An import goes down, never up or sideways (siblings do not import each other), no module
import graph has a circle, each third-party library has one home, and the physics cores and
the co-simulation path keep their promises about FMI."""

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("sandframe", "master", "soil_fmu", "frame_fmu", "sandframe_common")

# Rank of each unit: an import must go to a strictly lower rank, or stay inside its unit.
RANK = {
    "sandframe": 6,
    "master.cli": 6,
    "master.api": 5,
    "master.studies": 4,
    "master.cosim": 3,
    "master.output": 3,
    "master.fmu": 2,
    "master.analysis": 2,
    "soil_fmu": 1,
    "frame_fmu": 1,
    "sandframe_common": 0,
}
# Where each third-party library may be imported (by unit, or by module for the adapters).
HOMES = {
    "matplotlib": {"master.output"},
    "dask": {"master.studies"},
    "distributed": {"master.studies"},
    "fmpy": {"master.fmu", "master.cosim"},
    "pandas": {"master.api"},  # the API's to_dataframe, imported only there
    "tomli_w": {"master.api"},
    "pythonfmu": {"master.fmu", "soil_fmu.slave", "frame_fmu.slave", "sandframe_common.fmi_slave"},
}


def all_modules() -> dict[str, Path]:
    """Dotted module name -> file, for every module of our packages."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = all_modules()


def imports_of(module: str, path: Path) -> set[str]:
    """Every module ``module`` imports anywhere in its file, relative imports resolved."""
    is_pkg = path.name == "__init__.py"
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base if is_pkg else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            names.add(target)
            for a in node.names:  # `from pkg import module`
                if f"{target}.{a.name}" in MODULES:
                    names.add(f"{target}.{a.name}")
    return names


def unit_of(module: str) -> str | None:
    for unit in sorted(RANK, key=len, reverse=True):
        if module == unit or module.startswith(unit + "."):
            return unit
    return None


GRAPH = {m: imports_of(m, p) for m, p in MODULES.items()}


def test_the_layering_rule_covers_every_module():
    # A new sub-package must be given a rank, or the rule silently skips it.
    unranked = [m for m in MODULES if unit_of(m) is None and m != "master"]
    assert unranked == []


def test_every_import_goes_down_never_up_or_sideways():
    bad = []
    for module, targets in GRAPH.items():
        src = unit_of(module)
        for target in targets:
            dst = unit_of(target)
            if src is None or dst is None or dst == src:
                continue
            if RANK[dst] >= RANK[src]:
                bad.append(f"{module} imports {target} ({src} -> {dst})")
    assert bad == []


def test_no_circle_in_the_module_import_graph():
    ours = {m: {t for t in ts if t in MODULES and t != m} for m, ts in GRAPH.items()}
    # Importing a package's submodule runs the package's __init__ first: not a circle.
    ours = {m: {t for t in ts if not m.startswith(t + ".")} for m, ts in ours.items()}
    state, stack, circles = {}, [], []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for t in sorted(ours[m]):
            if state.get(t) == "open":
                circles.append(" -> ".join(stack[stack.index(t) :] + [t]))
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = "done"

    for m in sorted(ours):
        if m not in state:
            visit(m)
    assert circles == []


def test_each_third_party_library_has_one_home():
    bad = []
    for module, targets in GRAPH.items():
        for lib, homes in HOMES.items():
            if any(t == lib or t.startswith(lib + ".") for t in targets):
                if unit_of(module) not in homes and module not in homes:
                    bad.append(f"{module} imports {lib} (its home: {', '.join(sorted(homes))})")
    assert bad == []


def test_the_cosim_path_and_the_output_know_the_fmus_only_through_fmi():
    # The monolithic reference and the scene's validation use the cores by design; the
    # co-simulation loop, the FMU wrapper, the run folder and the plots do not.
    fmi_only = [m for m in MODULES if unit_of(m) in ("master.output", "master.fmu")]
    fmi_only += ["master.cosim.run", "master.cosim.loop", "master.cosim.component", "master.cosim.ssp"]
    bad = [f"{m} imports {t}" for m in fmi_only for t in GRAPH[m] if unit_of(t) in ("soil_fmu", "frame_fmu")]
    assert bad == []


def loaded_after(imports: str, watch) -> list[str]:
    code = f"import sys; {imports}; print(','.join(m for m in {tuple(watch)!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    return [m for m in out.stdout.strip().split(",") if m]


def test_physics_cores_load_no_fmi_or_plotting():
    cores = "import frame_fmu.model, soil_fmu.model, soil_fmu.packing"
    assert loaded_after(cores, ["fmpy", "pythonfmu", "matplotlib"]) == []


def test_starting_the_cli_loads_no_physics_package():
    master = "import master.cosim.run, master.cosim.component, master.cosim.scene, master.cli"
    assert loaded_after(master, ["frame_fmu", "soil_fmu"]) == []


@pytest.mark.skipif(
    shutil.which("ruff") is None and not (Path(sys.executable).parent / "ruff").exists(),
    reason="ruff not installed",
)
def test_ruff_clean():
    ruff = shutil.which("ruff") or str(Path(sys.executable).parent / "ruff")
    proc = subprocess.run([ruff, "check", "."], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout


def undocumented(node, prefix: str) -> list[str]:
    """Public functions and classes under ``node`` (methods included) without a docstring."""
    out = []
    for n in ast.iter_child_nodes(node):
        if isinstance(n, ast.FunctionDef | ast.ClassDef) and not n.name.startswith("_"):
            if ast.get_docstring(n) is None:
                out.append(f"{prefix}{n.name}")
            if isinstance(n, ast.ClassDef):
                out += undocumented(n, f"{prefix}{n.name}.")
    return out


def test_every_public_function_and_class_says_what_it_is_for():
    # A newcomer reads the docstring first: a public name without one is a gap in the map.
    missing = [name for m, p in MODULES.items() for name in undocumented(ast.parse(p.read_text()), f"{m}.")]
    assert missing == []
