"""The frozen plan of a scene: which FMUs run, with which parameters, the step and the signals
each FMU records (asked of the FMUs' own output tables)."""

import dataclasses
import functools
from dataclasses import dataclass, field

from sandframe_common.motion import DEFAULT_AMPLITUDE, DEFAULT_FREQUENCY_HZ

from .checks import check_run
from .schema import SOIL_FROM_BEDROCK


def soil_outputs(record_energy: bool = False, horizontal: bool = False) -> tuple[str, ...]:
    """The SoilDeposit FMU's outputs a run records by default (soil_fmu.config.OUTPUTS; the
    kinetic energy only with record_energy, it is 0 otherwise; the horizontal ones only where
    the base moves horizontally), probes apart."""
    from soil_fmu.config import HORIZONTAL_OUTPUTS, OUTPUTS

    return tuple(
        name
        for name, _ in OUTPUTS
        if (record_energy or name != "kinetic_energy") and (horizontal or name not in HORIZONTAL_OUTPUTS)
    )


def probe_signals(n_probes: int, horizontal: bool = False) -> tuple[str, ...]:
    """The soil FMU's probe outputs of a deposit with ``n_probes`` layer interfaces (the
    horizontal ones where the base moves horizontally)."""
    from soil_fmu.config import PROBE_OUTPUTS

    wanted = {f"probe{k}_" for k in range(1, n_probes + 1)}
    return tuple(
        name
        for name, _ in PROBE_OUTPUTS
        if name[: name.index("_") + 1] in wanted and (horizontal or not name.endswith("_x"))
    )


@functools.cache
def soil_output_names() -> frozenset[str]:
    """Every output name of the soil FMU (probes included), asked of its table once."""
    from soil_fmu.config import OUTPUTS, PROBE_OUTPUTS

    return frozenset(n for n, _ in OUTPUTS + PROBE_OUTPUTS)


def is_soil_signal(name: str) -> bool:
    """Whether a recorded signal comes from the soil FMU (not a frame's, not the bedrock twin's)."""
    return name in soil_output_names()


def frame_outputs(sway: bool = True) -> tuple[str, ...]:
    """The CrackedFrame FMU's outputs as built by default (frame_fmu.config.output_names), the
    sway ones with ``sway``; a run records what the built FMU's modelDescription lists
    (master.cosim.loop.frame_signals_of)."""
    from frame_fmu.config import output_names

    return output_names(sway=sway)


def is_sway_output(name: str) -> bool:
    """Whether a frame output (without its structure's label) is a sway output, recorded only
    where the base moves horizontally (frame_fmu.config.is_sway_output)."""
    from frame_fmu.config import is_sway_output as of_frame

    return of_frame(name)


BEDROCK_SIGNALS = ("bedrock_acceleration",)
BEDROCK_SIGNALS_X = ("bedrock_acceleration_x",)  # the bedrock twin's horizontal component


def default_bedrock() -> dict:
    """The base motion a scene without [bedrock] gets: the paper's harmonic displacement."""
    return {"kind": "displacement", "amplitude": DEFAULT_AMPLITUDE, "frequency_hz": DEFAULT_FREQUENCY_HZ}


@dataclass(frozen=True)
class Plan:
    """What a scene asks for: which FMUs run, their parameters, the step and the signals.

    Frozen: a changed scene is a new plan, validated again (:meth:`with_changes`). Build one
    from a scene with :func:`load` or :func:`plan_from_dict`."""

    name: str
    duration_s: float = 0.5
    step_s: float = 1e-3
    order: str = "gauss-seidel"
    output_interval_steps: int = 1
    bedrock: dict = field(default_factory=default_bedrock)
    bedrock_x: dict | None = None  # the horizontal base motion ([bedrock_x]); None: vertical only
    soil: dict | None = None
    structure: dict | None = None
    sweep: dict | None = None
    variants: dict[str, dict] | None = None  # label -> parameters, set by programs (reproduce)
    signals: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    signals_are_default: bool = True  # no [outputs] signals: record all the FMUs' outputs
    analysis: dict = field(default_factory=dict)  # [analysis]: damping, smoothing_b (analysis.site)
    start_from: tuple | None = None  # (run folder, t [s]): fork the soil from a checkpoint
    max_grain_steps: float = 1e12  # refuse a run estimated above this many grain-steps
    # The scene as given (TOML text) and the folder its relative paths are taken from: what a
    # run folder's scene.toml records. None for a plan changed in Python (with_changes).
    source_text: str | None = field(default=None, compare=False, repr=False)
    source_dir: str | None = field(default=None, compare=False, repr=False)

    def with_changes(self, **changes) -> "Plan":
        """A new plan with ``changes`` (dataclass fields), checked as a whole again; its
        warnings are the new plan's own. ``signals=None`` picks every available signal."""
        pick_all = "signals" in changes and changes["signals"] is None
        if pick_all:
            changes = {**changes, "signals": (), "signals_are_default": True}
        plan = dataclasses.replace(self, warnings=(), source_text=None, source_dir=None, **changes)
        if pick_all:
            plan = dataclasses.replace(plan, signals=plan.available_signals())
        return dataclasses.replace(plan, warnings=check_run(plan))

    @property
    def structures(self) -> dict[str, dict]:
        """label -> CrackedFrame parameters: one per sweep value (all driven by the same soil
        output), or a single one labelled ''."""
        if self.variants is not None:
            return {label: dict(p) for label, p in self.variants.items()}
        if self.structure is None:
            return {}
        if not self.sweep:
            return {"": dict(self.structure)}
        key = self.sweep["key"]
        return {f"{key}={v}": {**self.structure, key: v} for v in self.sweep["values"]}

    def frame_signals(self) -> tuple[str, ...]:
        """Every structure's default outputs (sway ones where the base moves horizontally),
        prefixed with its label where there are several."""
        outputs = frame_outputs(self.horizontal) if self.structures else ()
        return tuple(s if not label else f"{label}/{s}" for label in self.structures for s in outputs)

    @property
    def n_steps(self) -> int:
        """Communication steps of the run."""
        return max(1, round(self.duration_s / self.step_s))

    def soil_parameters(self) -> dict:
        """The SoilDeposit FMU's parameters: [soil] plus the base motion from [bedrock]."""
        from soil_fmu.config import X_PREFIX

        params = dict(self.soil or {})
        for prefix, b in (("", self.bedrock), (X_PREFIX, self.bedrock_x)):
            if b is None:
                continue
            params[prefix + "excitation_kind"] = b.get("kind", "displacement")
            for key in SOIL_FROM_BEDROCK[1:]:
                if key in b:
                    params[prefix + key] = b[key]
        return params

    @property
    def horizontal(self) -> bool:
        """Whether the base moves horizontally ([bedrock_x] with a kind other than 'none')."""
        return self.bedrock_x is not None and self.bedrock_x.get("kind") != "none"

    @property
    def n_probes(self) -> int:
        """Layer interfaces the soil FMU measures: n_layers - 1 with [soil] record_probes."""
        if not (self.soil or {}).get("record_probes", False):
            return 0
        return int(self.soil.get("n_layers", 4)) - 1

    def available_signals(self) -> tuple[str, ...]:
        """Every signal this plan's FMUs (or the bedrock twin) can record."""
        if self.soil is not None:
            sig = soil_outputs(bool(self.soil.get("record_energy", False)), self.horizontal) + probe_signals(
                self.n_probes, self.horizontal
            )
        else:
            sig = BEDROCK_SIGNALS + (BEDROCK_SIGNALS_X if self.horizontal else ())
        return sig + self.frame_signals()
