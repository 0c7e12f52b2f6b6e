"""pythonfmu adapter: the SoilDeposit co-simulation FMU over :class:`soil_fmu.model.SoilModel`.

``__init__`` only registers variables; the deposit is settled (or loaded from the
on-disk cache) in ``exit_initialization_mode``, never inside the first doStep.
The build copies this file under a unique module name; imports are absolute.
"""

from pythonfmu import (
    Boolean,
    DefaultExperiment,
    Fmi2Causality,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
    String,
)
from pythonfmu.enums import Fmi2Initial, Fmi2Status

_OUTPUTS = (
    ("surface_acceleration", "mean vertical acceleration of the surface band over the last step [m/s2]"),
    ("surface_velocity", "mean vertical velocity of the surface band [m/s]"),
    ("surface_displacement", "mean vertical displacement of the surface band from its settled height [m]"),
    ("bedrock_acceleration", "bedrock vertical acceleration, mean over the last step [m/s2]"),
    ("bedrock_velocity", "bedrock vertical velocity [m/s]"),
    ("bedrock_displacement", "bedrock vertical displacement [m]"),
    ("base_force", "mean normal force of the grains on the bedrock over the last step [N]"),
    ("max_overlap_ratio", "largest contact overlap / grain radius during the last step [-] (health)"),
    ("kinetic_energy", "kinetic energy of the grains [J] (0 unless record_energy)"),
)


class SoilDeposit(Fmi2Slave):
    author = "sandframe"
    # The paper's 3 s at a 1 ms communication step.
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=3.0, step_size=1e-3)
    description = (
        "2D DEM sand deposit (round grains, spring-dashpot contacts, Coulomb friction, gravity, "
        "layers) in a laterally periodic column shaken vertically at its rigid base; outputs the "
        "free-surface acceleration"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.model = None
        self.init_error = ""
        self.width_m = 1.0
        self.n_layers = 4
        self.n_grains = 4000
        self.deposit_height_m = 1.9
        self.preset = "dense"
        self.density_kg_m3 = 2600.0
        self.k_n = 1.2e6
        self.k_s = 9.6e5
        self.restitution = 0.5
        self.friction = 0.5
        self.rolling_friction = 0.0
        self.mass_model = "sphere"
        self.disk_thickness_m = 1.0
        self.gravity_m_s2 = 9.81
        self.seed = 1
        self.excitation_kind = "displacement"
        self.amplitude = 4e-4
        self.frequency_hz = 20.0
        self.record_file = ""
        self.dt_fraction = 0.02
        self.dt_s = 0.0
        self.allow_unstable = False
        self.threads = 0
        self.surface_band_diameters = 2.0
        self.record_energy = False
        self.bedrock_acceleration_input = 0.0
        for name, _ in _OUTPUTS:
            setattr(self, name, 0.0)
        self.dt_used_s = 0.0
        self.stability_limit_s = 0.0
        self.settled_height_m = 0.0
        self.grains_total = 0

        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name, kind, desc in (
            ("width_m", Real, "width of the laterally periodic column [m]"),
            ("n_layers", Integer, "number of equal layers, bottom first [-]"),
            (
                "n_grains",
                Integer,
                "grains in the deposit; their size is set so they fill deposit_height_m [-]",
            ),
            ("deposit_height_m", Real, "target deposit height that sizes the grains [m]"),
            ("preset", String, "'dense', 'medium' or 'loose' (settling friction and stiffness scale)"),
            ("density_kg_m3", Real, "grain density [kg/m3]"),
            ("k_n", Real, "normal contact stiffness [N/m] (before the preset's scale)"),
            ("k_s", Real, "tangential contact stiffness [N/m] (before the preset's scale)"),
            ("restitution", Real, "normal restitution coefficient e_n, 0 < e_n <= 1 [-]"),
            ("friction", Real, "dynamic friction coefficient mu_d >= 0 [-] (0 skips tangential work)"),
            ("rolling_friction", Real, "rolling resistance coefficient >= 0 [-] (0 = off)"),
            ("mass_model", String, "'sphere' (4/3 pi r^3 rho) or 'disk' (pi r^2 t rho)"),
            ("disk_thickness_m", Real, "disk thickness t for mass_model='disk' [m]"),
            ("gravity_m_s2", Real, "gravitational acceleration [m/s2]"),
            ("seed", Integer, "random seed of the deposit generation [-]"),
            (
                "excitation_kind",
                String,
                "'displacement' | 'velocity' | 'acceleration' (A sin 2 pi f t), 'record', 'input', 'none'",
            ),
            ("amplitude", Real, "harmonic amplitude A [m, m/s or m/s2 by excitation_kind]"),
            ("frequency_hz", Real, "harmonic frequency f [Hz]"),
            ("record_file", String, "two-column file (time [s], acceleration [m/s2]) for 'record'"),
            ("dt_fraction", Real, "automatic DEM step as a fraction of the shortest contact period [-]"),
            ("dt_s", Real, "explicit DEM step [s], 0 = automatic"),
            ("allow_unstable", Boolean, "allow dt_s above the stability limit (instability is then stopped)"),
            ("threads", Integer, "force-pass threads, 0 = automatic (numba's threads from 2000 grains) [-]"),
            ("surface_band_diameters", Real, "surface band thickness in mean grain diameters [-]"),
            ("record_energy", Boolean, "compute the kinetic energy output each step"),
        ):
            self.register_variable(kind(name, description=desc, **par))
        self.register_variable(
            Real(
                "bedrock_acceleration_input",
                causality=Fmi2Causality.input,
                description="bedrock acceleration for excitation_kind='input' [m/s2]",
            )
        )
        out = dict(
            causality=Fmi2Causality.output, variability=Fmi2Variability.continuous, initial=Fmi2Initial.exact
        )
        for name, desc in _OUTPUTS:
            self.register_variable(Real(name, description=desc, **out))
        local = dict(
            causality=Fmi2Causality.local, variability=Fmi2Variability.fixed, initial=Fmi2Initial.calculated
        )
        self.register_variable(Real("dt_used_s", description="DEM time step in use [s]", **local))
        self.register_variable(
            Real("stability_limit_s", description="estimated DEM stability limit [s]", **local)
        )
        self.register_variable(
            Real("settled_height_m", description="free-surface height after settling [m]", **local)
        )
        self.register_variable(Integer("grains_total", description="number of grains [-]", **local))

    def soil_config(self):
        from soil_fmu.config import (
            Deposit,
            Excitation,
            Numerics,
            Outputs,
            SoilConfig,
            apply_preset,
            default_layers,
            read_record,
        )

        layers = default_layers(
            n_layers=int(self.n_layers),
            n_grains=int(self.n_grains),
            height_m=self.deposit_height_m,
            width_m=self.width_m,
            density_kg_m3=self.density_kg_m3,
            k_n=self.k_n,
            k_s=self.k_s,
            restitution=self.restitution,
            friction=self.friction,
            rolling_friction=self.rolling_friction,
        )
        deposit = Deposit(
            width_m=self.width_m,
            layers=layers,
            mass_model=str(self.mass_model),
            disk_thickness_m=self.disk_thickness_m,
            gravity_m_s2=self.gravity_m_s2,
            seed=int(self.seed),
        )
        deposit = apply_preset(deposit, str(self.preset))
        kind = str(self.excitation_kind)
        rec_t, rec_a = read_record(self.record_file) if kind == "record" else ((), ())
        excitation = Excitation(
            kind=kind,
            amplitude=self.amplitude,
            frequency_hz=self.frequency_hz,
            record_time_s=rec_t,
            record_acceleration_m_s2=rec_a,
        )
        numerics = Numerics(
            dt_fraction=self.dt_fraction,
            dt_s=self.dt_s,
            allow_unstable=bool(self.allow_unstable),
            threads=int(self.threads),
        )
        outputs = Outputs(surface_band_diameters=self.surface_band_diameters, energy=bool(self.record_energy))
        return SoilConfig(deposit=deposit, excitation=excitation, numerics=numerics, outputs=outputs)

    def exit_initialization_mode(self):
        from soil_fmu.model import SoilModel

        try:
            self.model = SoilModel(self.soil_config())
        except ValueError as err:
            # Raising here would reach pythonfmu 0.7 as fmi2Fatal, and that path corrupts the
            # interpreter (a later garbage collection segfaults, seen here). So: log the error,
            # keep no model, and discard every doStep with the same message.
            self.init_error = f"SoilDeposit: bad parameter: {err}"
            self.log(self.init_error, Fmi2Status.error)
            return
        m = self.model
        self.dt_used_s = m.dt_s
        self.stability_limit_s = m.stability_limit_s
        self.settled_height_m = m.deposit_height_m
        self.grains_total = m.n_grains
        self.log(
            f"SoilDeposit: {m.n_grains} grains, {m.mass_model} mass, dt = {m.dt_s:.4g} s, "
            f"surface at {m.deposit_height_m:.4g} m ({'cached' if m.from_cache else 'settled now'})"
        )
        self._publish()

    def _publish(self):
        for name, _ in _OUTPUTS:
            setattr(self, name, float(getattr(self.model, name)))

    def do_step(self, current_time, step_size):
        if self.model is None:
            self.log(self.init_error or "SoilDeposit: not initialised", Fmi2Status.error)
            return False
        from soil_fmu.system import SoilInstabilityError

        try:
            self.model.advance(current_time, step_size, float(self.bedrock_acceleration_input))
        except (ValueError, SoilInstabilityError) as err:
            # pythonfmu 0.7 maps exceptions to fmi2Fatal; report an error and discard the step.
            self.log(f"SoilDeposit: {err}", Fmi2Status.error)
            return False
        self._publish()
        return True
