"""The paper's examples as runs: the deposit, the structures, the base motion and the plan of
each run, read from the shipped scenes of the examples (master/scenes/example1_column.toml,
example2_frame_surface.toml; example3_<preset>.toml differ from example 2 only in the preset),
so that the scenes a user runs and the runs ``sandframe reproduce`` makes are one definition."""

import functools
import tomllib

from master.analysis.signals import top_node
from master.cosim.scene import SCENE_DIR, Plan, frame_outputs
from sandframe_common.errors import ConfigError
from soil_fmu.config import SoilConfig

from ..accuracy import consistent_material

# What the paper reports for the trends it states as numbers (its Figs. 6-11).
PAPER = {
    "frame_damaged_vs_intact_bedrock_pct": 34.73,
    "frame_damaged_vs_intact_surface_pct": 32.33,
    "frame_acc_damaged_vs_intact_bedrock_pct": 28.25,
    "dense_vs_loose_pct": 30.61,
}
PRESETS = ("dense", "medium", "loose")  # example3_<preset>.toml
TOP = top_node(frame_outputs())  # the frame FMU's top output node
# The quick variant: the same four layers in 400 grains, 0.3 m x 0.4 m (a test of the machinery,
# not of the paper's deposit).
QUICK_SOIL = {"width_m": 0.3, "n_layers": 4, "n_grains": 400, "deposit_height_m": 0.4}
QUICK_DURATION_S = 0.5


@functools.cache
def _scene(name: str) -> dict:
    return tomllib.loads((SCENE_DIR / f"{name}.toml").read_text(encoding="utf-8"))


def frame_scene() -> dict:
    """Paper example 2 (the damaged frame on the dense deposit): its tables."""
    return _scene("example2_frame_surface")


def column_scene() -> dict:
    """Paper example 1 (the column over a crack-depth sweep): its tables."""
    return _scene("example1_column")


def column_ratios() -> tuple[float, ...]:
    """The column's crack depth ratios a/h (example 1's sweep)."""
    return tuple(float(v) for v in column_scene()["sweep"]["values"])


COLUMN_RATIOS = column_ratios()


def bedrock() -> dict:
    """The base motion of the examples ([bedrock] of example 2)."""
    return dict(frame_scene()["bedrock"])


def excitation_hz() -> float:
    """The examples' excitation frequency [Hz]: where the Fourier ratio is read."""
    return float(bedrock()["frequency_hz"])


def step_s() -> float:
    """The examples' communication step [s]."""
    return float(frame_scene()["run"]["step_s"])


def duration_s(quick: bool) -> float:
    """The examples' duration [s] (the quick variant's apart)."""
    return QUICK_DURATION_S if quick else float(frame_scene()["run"]["duration_s"])


def paper_soil(quick: bool, n_grains: int | None = None) -> dict:
    """The soil of the paper's examples (or the quick 400-grain deposit), its preset left to
    the caller; with ``n_grains``, the same column of the same sand in that many grains: k_n,
    k_s scaled by r / r_ref, r_ref the mean radius of the paper's grain count
    (soil.stiffness_reference_radius_m), so a finer level resolves the paper's continuum
    instead of making a stiffer one (docs: "Is the paper's 4000 enough?")."""
    if quick:
        soil = dict(QUICK_SOIL)
    else:
        soil = {k: v for k, v in frame_scene()["soil"].items() if k != "preset"}
    if n_grains is None or int(n_grains) == soil["n_grains"]:
        return soil
    soil = {**consistent_material(soil), "n_grains": int(n_grains)}  # as the accuracy ladder refines
    try:  # a bad count refused here, before any run, not by every run on the workers
        SoilConfig.from_parameters(soil)
    except ConfigError as e:
        raise ConfigError(f"reproduce --grains: {e}") from None
    return soil


def structures() -> dict[str, dict]:
    """The frames and columns of the paper's examples, by label: example 2's frame damaged and
    intact, example 1's column at each a/h of its sweep."""
    frame = dict(frame_scene()["structure"])
    damaged = float(frame["storey_crack_depth_ratios"])
    out = {
        "frame_intact": {**frame, "storey_crack_depth_ratios": "0"},
        "frame_damaged": {**frame, "storey_crack_depth_ratios": f"{damaged:g}"},
    }
    column = dict(column_scene()["structure"])
    key = column_scene()["sweep"]["key"]
    for r in COLUMN_RATIOS:
        out[f"column_ah{r:.1f}"] = {**column, key: r}
    return out


def frames() -> dict[str, dict]:
    """The frames alone (what the bedrock-driven run drives)."""
    return {k: v for k, v in structures().items() if k.startswith("frame")}


def plan(name, soil, duration_s, variants, ramp_cycles: int = 0) -> Plan:
    """The plan of one reproduction run (validated like a scene): the soil (None: on bedrock),
    its structures by label, and only the signals the trend table reads."""
    p = Plan(
        name=name,
        duration_s=duration_s,
        step_s=step_s(),
        bedrock=bedrock(),
        soil=soil,
        variants=variants,
        structure=next(iter(variants.values())) if variants else None,
    )
    keep = ("surface_acceleration", "bedrock_acceleration")
    top = top_node(p.available_signals())
    signals = tuple(
        s
        for s in p.available_signals()
        if s in keep or s.endswith((f"{top}.displacement", f"{top}.acceleration"))
    )
    return p.with_changes(
        bedrock={**p.bedrock, "ramp_cycles": ramp_cycles}, signals=signals, signals_are_default=False
    )
