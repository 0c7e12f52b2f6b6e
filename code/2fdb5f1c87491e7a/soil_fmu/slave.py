"""pythonfmu adapter: the SoilDeposit co-simulation FMU over :class:`soil_fmu.model.SoilModel`.

A table, not logic: the parameters come from ``soil_fmu.config.PARAMETERS`` and become a
:class:`~soil_fmu.config.SoilConfig` through ``SoilConfig.from_parameters``; the guarded
base (sandframe_common.fmi_slave) handles statuses. ``__init__`` only registers variables;
the deposit is settled (or loaded from the on-disk cache) in ``exit_initialization_mode``.
The build copies this file under a unique module name; imports are absolute.
"""

import os
import sys
import time

try:  # inside an FMU: run the packages it carries, from a stable per-user copy (warm numba cache)
    import sandframe_bootstrap
except ImportError:  # in-process or at build time: the installed packages
    sandframe_bootstrap = None
if sandframe_bootstrap is not None:
    sandframe_bootstrap.use_bundle(os.path.dirname(os.path.abspath(__file__)))
    sandframe_bootstrap.require(os.path.dirname(os.path.abspath(__file__)))  # numpy & co., or what to do

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial

from sandframe_common.fmi_slave import GuardedSlave
from soil_fmu.config import MAX_PROBES, OUTPUTS, PARAMETERS, PROBE_OUTPUTS

_OUTPUTS = OUTPUTS  # (name, description): the model sets these attributes after each step
_LOCALS = (
    ("dt_used_s", Real, "DEM time step in use [s]", "dt_s"),
    ("stability_limit_s", Real, "estimated DEM stability limit [s]", "stability_limit_s"),
    ("settled_height_m", Real, "free-surface height after settling [m]", "deposit_height_m"),
    ("grains_total", Integer, "number of grains [-]", "n_grains"),
    ("surface_band_height_m", Real, "settled mean height of the surface band above the base [m]",
     "surface_band_height_m"),
    ("probes_total", Integer, "layer-interface probes measured (0 unless record_probes) [-]", "n_probes"),
    ("base_contact_used", String, "the base in use: 'plane' (flat, frictional) or 'rough' (the grains "
     "resting on it fixed to it)", "base_contact"),
    ("fixed_grains_total", Integer, "grains fixed to a rough base (0 on the plane) [-]", "n_fixed"),
    ("settled_packing_fraction", Real, "bulk packing fraction (2D area fraction) of the settled deposit [-]",
     "deposit_state:packing_fraction"),
    ("settled_void_ratio", Real, "bulk void ratio of the settled deposit [-]", "deposit_state:void_ratio"),
    ("settled_coordination_number", Real, "mean contacts per grain in the settled deposit's bulk [-]",
     "deposit_state:coordination_number"),
    ("settled_mechanical_coordination_number", Real, "contacts per grain, rattlers excluded, in the bulk [-]",
     "deposit_state:mechanical_coordination_number"),
    ("settled_rattler_fraction", Real, "fraction of the bulk's grains that are rattlers (< 2 contacts) [-]",
     "deposit_state:rattler_fraction"),
    ("settled_k0", Real, "lateral / vertical stress ratio K0 of the settled bulk [-]", "deposit_state:k0"),
    ("deposit_state", String, "the settled deposit measured: JSON (packing fraction, void ratio, "
     "coordination, rattlers, stress profile, K0, per layer; soil_fmu.measure), zlib-compressed, "
     "base64", "deposit_state_packed"),
)  # fmt: skip
_CAST = {Real: float, Integer: int, String: str}
_ZERO = {Real: 0.0, Integer: 0, String: ""}
_PROBE_HEIGHTS = tuple(
    (f"probe{k}_height_m", f"settled mean height of the band at layer interface {k} above the base [m]")
    for k in range(1, MAX_PROBES + 1)
)


class SettleProgress:
    """Settling progress on stderr, a line every few seconds once settling takes long.

    The line names the end condition (soil_fmu.packing.settle): the kinetic energy below
    ``threshold`` x sum(m g r) is not the end by itself - released, the deposit must also stay
    put - so a ratio below the threshold that goes on is a packing that moved when released."""

    def __init__(self, name: str, threshold: float | None = None):
        self.name, self.t0, self.last = name, time.perf_counter(), time.perf_counter()
        self.threshold = threshold

    def __call__(self, t_sim: float, ke_ratio: float) -> None:
        now = time.perf_counter()
        if now - self.last >= 5.0:
            self.last = now
            sys.stderr.write(
                f"{self.name}: settling the deposit: {t_sim:.3f} s simulated, kinetic energy ratio "
                f"{ke_ratio:.2g} ({self._until()}), {now - self.t0:.0f} s elapsed\n"
            )
            sys.stderr.flush()

    def _until(self) -> str:
        if self.threshold is None:
            return "done below the settle threshold and at rest when released"
        return f"done below {self.threshold:g} and at rest when released"


class SoilDeposit(GuardedSlave):
    """The SoilDeposit co-simulation FMU: a table of variables over :class:`SoilModel`."""

    author = "sandframe"
    # 1 s at a 1 ms communication step: fmpy's simulate steps a co-simulation FMU at its output
    # interval, which it doubles while the run has more than 1000 of them (3 s gave 4 ms), so
    # a plain `fmpy simulate` gets 1 ms. For the paper's 3 s: --stop-time 3 --output-interval 1e-3.
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-3)
    description = (
        "2D DEM sand deposit (round grains, spring-dashpot contacts, Coulomb friction, gravity, "
        "layers) in a laterally periodic column shaken at its rigid base, vertically, horizontally or both; "
        "outputs the free-surface motion"
    )
    parameters = PARAMETERS

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.bedrock_acceleration_input = 0.0
        self.bedrock_acceleration_x = 0.0
        for name, kind, _, _ in _LOCALS:
            setattr(self, name, _ZERO[kind])
        self.register_variable(
            Real(
                "bedrock_acceleration_input",
                causality=Fmi2Causality.input,
                description="bedrock acceleration for excitation_kind='input' [m/s2]",
            )
        )
        self.register_variable(
            Real(
                "bedrock_acceleration_x",
                causality=Fmi2Causality.input,
                description="horizontal bedrock acceleration for x_excitation_kind='input' [m/s2]",
            )
        )
        out = dict(
            causality=Fmi2Causality.output, variability=Fmi2Variability.continuous, initial=Fmi2Initial.exact
        )
        for name, desc in _OUTPUTS + PROBE_OUTPUTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, description=desc, **out))
        local = dict(
            causality=Fmi2Causality.local, variability=Fmi2Variability.fixed, initial=Fmi2Initial.calculated
        )
        for name, kind, desc, _ in _LOCALS:
            self.register_variable(kind(name, description=desc, **local))
        for name, desc in _PROBE_HEIGHTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, description=desc + " (0 beyond probes_total)", **local))
        self._probe_names = ()

    def build_model(self, values: dict):
        """The soil model of the FMU's parameters (settled now or loaded from the cache)."""
        from soil_fmu.config import SoilConfig
        from soil_fmu.model import SoilModel

        config = SoilConfig.from_parameters(values)
        m = SoilModel(config, progress=SettleProgress(self.instance_name, config.deposit.settle_ke_ratio))
        for name, kind, _, attr in _LOCALS:
            # "deposit_state:key": a number of the measured deposit record (soil_fmu.measure)
            value = m.deposit_state[attr[14:]] if attr.startswith("deposit_state:") else getattr(m, attr)
            setattr(self, name, _CAST[kind](value))
        for k, height in enumerate(m.probe_height_m):
            setattr(self, _PROBE_HEIGHTS[k][0], float(height))
        quantities = ("acceleration", "displacement", "acceleration_x", "displacement_x")
        probes = range(1, m.n_probes + 1)
        self._probe_names = tuple(tuple(f"probe{k}_{q}" for q in quantities) for k in probes)
        self.log(
            f"SoilDeposit: {m.n_grains} grains, {m.mass_model} mass, dt = {m.dt_s:.4g} s, "
            f"surface at {m.deposit_height_m:.4g} m ({'cached' if m.from_cache else 'settled now'})"
        )
        return m

    def step(self, t: float, h: float) -> None:
        """Advance the model over one communication step."""
        self.model.advance(t, h, float(self.bedrock_acceleration_input), float(self.bedrock_acceleration_x))

    def publish(self) -> None:
        """Copy the model's outputs into the FMU's variables."""
        m = self.model
        for name, _ in _OUTPUTS:
            setattr(self, name, float(getattr(m, name)))
        for k, (acc, disp, acc_x, disp_x) in enumerate(self._probe_names):  # none unless record_probes
            setattr(self, acc, float(m.probe_acceleration[k]))
            setattr(self, disp, float(m.probe_displacement[k]))
            setattr(self, acc_x, float(m.probe_acceleration_x[k]))
            setattr(self, disp_x, float(m.probe_displacement_x[k]))
