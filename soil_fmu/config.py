"""Frozen, validated configuration of the soil deposit (SI units throughout).

Defaults follow the paper's Table 1 and the model page (docs/model.md): grain density
2600 kg/m3, k_n = 1.2e6 N/m, k_s = 9.6e5 N/m, 4000 grains in four layers filling
about 1.9 m; e_n = 0.5, mu_d = 0.5; radii uniform in [0.8, 1.2] x mean; a laterally
periodic column 1.0 m wide; sphere mass (4/3) pi r^3 rho unless ``mass_model='disk'``.

Presets (Fig. 11 has no numbers, these are ours) are preparations of one sand: the grains,
their contacts and the friction they are shaken with are the scene's, and only how the deposit
was poured differs - the friction while it settles, as a fraction of the friction it is shaken
with (frictionless settling packs densest; the more friction, the looser, until a packing held up
by more friction than it is shaken with compacts as soon as it moves):

    preset   settling friction
    dense    0                       (the densest packing)
    medium   0.5 x shaking friction
    loose    0.8 x shaking friction  (the loosest that stands)

Measured on the paper's deposit over 8 seeds under a small-strain test (2 s of white noise at
0.05 m/s2 RMS; docs: the deposit, "What the presets are"): settled with 0.7 and 0.8 x its
friction it sank at most 0.0011 and 0.0013 % of its height; with 1.0 x, up to 2.3 % (some seeds
stand, some collapse: the edge of stability), with 2 x, 4 %.

A softer contact is a separate, explicit choice (``stiffness_scale``), not part of a density.
"""

import math
from dataclasses import dataclass, field, replace

from sandframe_common.broadband import (
    BROADBAND_KINDS,
    DEFAULT_BAND_HZ,
    RECORD_KINDS,
    broadband_record,
    check_broadband,
)
from sandframe_common.errors import (
    ConfigError,
    finite,
    require,
    require_int_range,
    require_nonnegative,
    require_positive,
    require_range,
)
from sandframe_common.motion import (
    DEFAULT_AMPLITUDE,
    DEFAULT_FREQUENCY_HZ,
    MAX_RAMP_CYCLES,
    check_base_motion,
    ramp_seconds,
)
from sandframe_common.params import Param, default_of, parse
from sandframe_common.records import read_record

TABLE1_DENSITY = 2600.0
TABLE1_KN = 1.2e6
TABLE1_KS = 9.6e5
ASSUMED_PACKING_FRACTION = 0.82  # 2D random dense packing, used only to size the default grains

# preset -> settling friction as a fraction of the shaking friction (the module docstring)
PRESETS = {"dense": 0.0, "medium": 0.5, "loose": 0.8}


@dataclass(frozen=True, kw_only=True)
class Layer:
    """One sand layer; layers are listed bottom first."""

    n_grains: int = 1000
    radius_min_m: float = 0.0089
    radius_max_m: float = 0.0133
    density_kg_m3: float = TABLE1_DENSITY
    k_n: float = TABLE1_KN
    k_s: float = TABLE1_KS
    restitution: float = 0.5
    friction: float = 0.5
    rolling_friction: float = 0.0

    def __post_init__(self):
        require(
            "n_grains (per layer)",
            self.n_grains,
            "an integer >= 1",
            isinstance(self.n_grains, int) and self.n_grains >= 1,
        )
        require_positive("radius_min_m", self.radius_min_m)
        require(
            "radius_max_m",
            self.radius_max_m,
            f">= radius_min_m = {self.radius_min_m}",
            finite(self.radius_max_m) and self.radius_max_m >= self.radius_min_m,
        )
        require_positive("density_kg_m3", self.density_kg_m3)
        require_positive("k_n", self.k_n)
        require_nonnegative("k_s", self.k_s)
        require(
            "restitution",
            self.restitution,
            "0 < e_n <= 1",
            finite(self.restitution) and 0.0 < self.restitution <= 1.0,
        )
        require_nonnegative("friction", self.friction)
        require_nonnegative("rolling_friction", self.rolling_friction)


def default_layers(
    n_layers: int = 4, n_grains: int = 4000, height_m: float = 1.9, width_m: float = 1.0, **overrides
) -> tuple[Layer, ...]:
    """Equal layers whose mean radius makes ``n_grains`` fill ``height_m`` at ``width_m``."""
    require("n_layers", n_layers, "an integer >= 1", isinstance(n_layers, int) and n_layers >= 1)
    require("n_grains", n_grains, f"an integer >= n_layers = {n_layers}", n_grains >= n_layers)
    require_positive("deposit_height_m", height_m)
    require_positive("width_m", width_m)
    rbar = grain_mean_radius_m(n_grains, height_m, width_m)
    per = [n_grains // n_layers + (1 if k < n_grains % n_layers else 0) for k in range(n_layers)]
    return tuple(
        Layer(n_grains=p, radius_min_m=0.8 * rbar, radius_max_m=1.2 * rbar, **overrides) for p in per
    )


def grain_mean_radius_m(n_grains: int, height_m: float = 1.9, width_m: float = 1.0) -> float:
    """Mean radius [m] of the grains (radii uniform in [0.8, 1.2] x mean) that ``n_grains``
    need to fill ``height_m`` x ``width_m`` at ASSUMED_PACKING_FRACTION."""
    mean_r2_factor = 1.0 + 0.4**2 / 12.0  # E[r^2] / rbar^2 for r uniform in [0.8, 1.2] rbar
    return math.sqrt(width_m * height_m * ASSUMED_PACKING_FRACTION / (n_grains * math.pi * mean_r2_factor))


def stiffness_at_radius(layers: tuple[Layer, ...], reference_radius_m: float) -> tuple[Layer, ...]:
    """Layers whose k_n and k_s, given for grains of mean radius ``reference_radius_m``, are
    scaled to their own mean radius r: k x r / r_ref.

    Why: with sphere mass m ~ r^3 and a fixed k, a wave crosses a grain in sqrt(m / k) ~ r^1.5,
    so v_p ~ r^-1/2 and smaller grains make a stiffer sand, not a finer model of the same one.
    With k ~ r the sand is a fixed continuum: seen as a slab one diameter 2r thick, its density
    m / (pi r^2 2r) and its modulus k / 2r do not depend on r, and v_p ~ 2r sqrt(k / m) stays.
    (Disk mass at a fixed thickness keeps the continuum with a fixed k: nothing to scale.)"""
    out = []
    for L in layers:
        s = 0.5 * (L.radius_min_m + L.radius_max_m) / reference_radius_m
        if abs(s - 1.0) < 1e-12:  # the reference's own grains: k exactly as given
            s = 1.0
        out.append(replace(L, k_n=L.k_n * s, k_s=L.k_s * s))
    return tuple(out)


@dataclass(frozen=True, kw_only=True)
class Excitation:
    """Prescribed bedrock motion along one axis (the vertical one, or ``SoilConfig.excitation_x``).

    kind: 'displacement' (y = A sin 2 pi f t, A in m), 'velocity' (v = A sin, A in m/s),
    'acceleration' (a = A sin, A in m/s2), 'record' (``record_time_s``,
    ``record_acceleration_m_s2``, linear between samples, zero after the end), 'white_noise' and
    'sweep' (records generated by sandframe_common.broadband from the band), 'input'
    (the acceleration is given each communication step, e.g. by the FMU input), or 'none'.
    Harmonic kinds start from the closed form at t = 0: a displacement A sin starts with
    the base velocity A 2 pi f (an impulsive start, as the paper's formula implies), unless
    ``ramp_cycles`` = N > 0: the prescribed quantity's amplitude then rises as
    (1 - cos(pi t / T)) / 2 over T = N / f, a start at rest in displacement, velocity and
    acceleration (sandframe_common.motion).
    """

    kind: str = "displacement"
    amplitude: float = DEFAULT_AMPLITUDE
    frequency_hz: float = DEFAULT_FREQUENCY_HZ
    ramp_cycles: int = 0
    record_time_s: tuple[float, ...] = ()
    record_acceleration_m_s2: tuple[float, ...] = ()
    record_pad: bool = False  # zero acceleration outside the record instead of a refused step

    def __post_init__(self):
        # Same checks as a structure driven by the bedrock directly (one place).
        check_base_motion(self.kind, self.amplitude, self.frequency_hz, self.record_acceleration_m_s2)
        require_int_range("ramp_cycles", self.ramp_cycles, 0, MAX_RAMP_CYCLES)
        if self.kind in RECORD_KINDS:
            t, a = self.record_time_s, self.record_acceleration_m_s2
            require(
                "record_file",
                len(t),
                "at least 2 samples and as many times as values",
                len(t) >= 2 and len(t) == len(a),
            )

    @property
    def ramp_s(self) -> float:
        """Length of the amplitude ramp [s] (0: the paper's impulsive start; records: none)."""
        return ramp_seconds(self.kind, self.ramp_cycles, self.frequency_hz)


@dataclass(frozen=True, kw_only=True)
class Deposit:
    """The deposit: layers (bottom first) in a laterally periodic column."""

    width_m: float = 1.0
    layers: tuple[Layer, ...] = field(default_factory=default_layers)
    mass_model: str = "sphere"
    disk_thickness_m: float = 1.0
    gravity_m_s2: float = 9.81
    seed: int = 1
    settle_friction: float = 0.0
    settle_ke_ratio: float = 1e-7

    def __post_init__(self):
        require_positive("width_m", self.width_m)
        require("n_layers", len(self.layers), "at least one layer", len(self.layers) >= 1)
        require("mass_model", self.mass_model, "'sphere' or 'disk'", self.mass_model in ("sphere", "disk"))
        require_positive("disk_thickness_m", self.disk_thickness_m)
        # Settling needs gravity; above 100 m/s2 (10 g) is no sand deposit on this planet.
        require_range("gravity_m_s2", self.gravity_m_s2, 0.0, 100.0, "m/s2", lo_open=True)
        require_int_range("seed", self.seed, 0, 2**63 - 1)
        require_nonnegative("settle_friction", self.settle_friction)
        require_positive("settle_ke_ratio", self.settle_ke_ratio)
        dmax = 2.0 * max(layer.radius_max_m for layer in self.layers)
        require(
            "width_m",
            self.width_m,
            f">= 2 grain diameters = {2 * dmax:.6g} m (the periodic column must hold a grain "
            "and its image apart)",
            self.width_m >= 2.0 * dmax,
        )

    @property
    def n_grains(self) -> int:
        """Grains in the deposit, over all layers."""
        return sum(layer.n_grains for layer in self.layers)

    @property
    def mean_radius_m(self) -> float:
        """Number-weighted mean grain radius [m]."""
        return sum(0.5 * (L.radius_min_m + L.radius_max_m) * L.n_grains for L in self.layers) / self.n_grains


@dataclass(frozen=True, kw_only=True)
class Numerics:
    """Time step and health limits.

    ``dt_fraction``: automatic step as a fraction of the shortest contact period
    T_c = 2 pi sqrt(m_eff,min / k_n,max) (default 0.04: about 12 steps per collision, which
    lasts T_c / 2; the largest step whose every metric of the paper's run stayed within noise of
    0.005's, paired by seed over 8 seeds: docs/validation/accuracy.md). Never above half the
    deposit's stability limit.
    ``dt_s``: an explicit step instead (0 = automatic); above the stability limit it is
    refused unless ``allow_unstable`` (then instability is detected and stopped).
    ``skin_ratio``: Verlet skin as a fraction of the mean radius (default 0.15: on the paper's
    run the force pass visits 2.37 listed pairs a grain instead of 2.54 at 0.3 and rebuilds the
    list every ~470 steps instead of ~1300; 1.05x faster over its 3 s, 0.1 1.06x:
    benchmarks/bench_skin.py). Any skin gives the same contacts; it changes the pairs' order,
    i.e. round-off.
    ``max_overlap_ratio``: overlap / radius that stops a run as unstable.
    ``threads``: force-pass threads; 0 = automatic (one or two, whichever is faster as the
    machine's load comes and goes: soil_fmu.threads). Threads 0, 1 and 2 give the same bits
    (the force sums go in the same chunks; under 3000 grains 0 and 1 run the plain one-chunk
    pass and never thread); 3 or more add them in more chunks (round-off).
    ``max_grains``: the largest deposit accepted (a bound on work and memory: about 0.4 kB
    and 40 ns per grain-step; 200 000 grains settle in minutes). Raise it knowingly.
    """

    dt_fraction: float = 0.04
    dt_s: float = 0.0
    allow_unstable: bool = False
    skin_ratio: float = 0.15
    max_overlap_ratio: float = 0.5
    threads: int = 0
    max_grains: int = 200_000

    def __post_init__(self):
        require_int_range("max_grains", self.max_grains, 1, 10**8)
        require(
            "dt_fraction",
            self.dt_fraction,
            "0 < dt_fraction <= 0.3",
            finite(self.dt_fraction) and 0.0 < self.dt_fraction <= 0.3,
        )
        require_nonnegative("dt_s", self.dt_s)
        require_positive("skin_ratio", self.skin_ratio)
        require_positive("max_overlap_ratio", self.max_overlap_ratio)
        require(
            "threads",
            self.threads,
            "an integer >= 0 (0 = automatic)",
            isinstance(self.threads, int) and self.threads >= 0,
        )


@dataclass(frozen=True, kw_only=True)
class Outputs:
    """What the soil model measures. ``surface_band_diameters``: the surface band is the
    grains whose top lies within this many mean diameters of the free surface after
    settling. ``probes``: mean acceleration and displacement of a band one mean diameter
    thick at each layer interface (the depth profile; off, the model keeps no probe group).
    ``energy``: kinetic energy each step (costs an O(N) pass)."""

    surface_band_diameters: float = 2.0
    probes: bool = False
    energy: bool = False

    def __post_init__(self):
        require_positive("surface_band_diameters", self.surface_band_diameters)


@dataclass(frozen=True, kw_only=True)
class SoilConfig:
    """Everything the soil core needs: deposit, excitation, numerics, outputs (frozen, validated)."""

    deposit: Deposit = field(default_factory=Deposit)
    excitation: Excitation = field(default_factory=Excitation)
    # The horizontal component (along the periodic x; kind 'none': the paper's vertical shaking)
    excitation_x: Excitation = field(default_factory=lambda: Excitation(kind="none"))
    # 'plane' (a flat frictional base), 'rough' (the grains on it fixed to it) or 'auto' (rough
    # with a horizontal component, else plane): BASE_CONTACTS
    base_contact: str = "auto"
    numerics: Numerics = field(default_factory=Numerics)
    outputs: Outputs = field(default_factory=Outputs)
    # Density as input (soil_fmu.density): the settling friction is chosen to reach one of
    # these; 0 and -1: not set (the deposit's own settling friction, e.g. its preset's).
    packing_fraction_target: float = 0.0
    relative_density: float = -1.0

    @property
    def density_target(self) -> dict | None:
        """{'packing_fraction_target' or 'relative_density': value}, or None when not set."""
        if self.packing_fraction_target > 0.0:
            return {"packing_fraction_target": self.packing_fraction_target}
        if self.relative_density >= 0.0:
            return {"relative_density": self.relative_density}
        return None

    def __post_init__(self):
        check_density_target(self.packing_fraction_target, self.relative_density)
        require("base_contact", self.base_contact, " | ".join(map(repr, BASE_CONTACTS)),
                self.base_contact in BASE_CONTACTS)  # fmt: skip
        n = self.deposit.n_grains
        if n > self.numerics.max_grains:
            raise ConfigError(
                f"n_grains = {n} is not allowed: expected at most max_grains = {self.numerics.max_grains} "
                f"(about {estimated_memory_mb(n):.0f} MB and minutes of settling per 100 000 grains; "
                "set max_grains higher to run it anyway)"
            )

    @classmethod
    def from_parameters(cls, mapping: dict) -> "SoilConfig":
        """The config from SoilDeposit parameters (names of :data:`PARAMETERS`; missing ones
        take their defaults). Raises ConfigError naming the parameter, value and range."""
        p = parse(PARAMETERS, mapping)
        layers = default_layers(
            n_layers=p["n_layers"],
            n_grains=p["n_grains"],
            height_m=p["deposit_height_m"],
            width_m=p["width_m"],
            **{
                k: p[k]
                for k in ("density_kg_m3", "k_n", "k_s", "restitution", "friction", "rolling_friction")
            },
        )
        r_ref = p["stiffness_reference_radius_m"]
        if r_ref != 0.0:
            require_range("stiffness_reference_radius_m", r_ref, 0.0, 1.0, "m (0: k_n, k_s as given)",
                          lo_open=True)  # fmt: skip
            require(
                "stiffness_reference_radius_m",
                r_ref,
                "0 with mass_model='disk' (disk mass at a fixed thickness keeps the continuum with a "
                "fixed k: scaling k with the radius would change it)",
                p["mass_model"] == "sphere",
            )
            layers = stiffness_at_radius(layers, r_ref)
        require_range(
            "stiffness_scale", p["stiffness_scale"], 0.0, 100.0, "(1: k_n, k_s as given)", lo_open=True
        )
        layers = scale_stiffness(layers, p["stiffness_scale"])
        deposit = Deposit(
            width_m=p["width_m"],
            layers=layers,
            mass_model=p["mass_model"],
            disk_thickness_m=p["disk_thickness_m"],
            gravity_m_s2=p["gravity_m_s2"],
            seed=p["seed"],
        )
        deposit = apply_preset(deposit, p["preset"])
        if p["settle_friction"] != -1.0:  # the preparation asked for directly, not the preset's
            require_range("settle_friction", p["settle_friction"], 0.0, 10.0, "(-1: the preset's)")
            target = "packing_fraction" if p["packing_fraction"] != 0.0 else "relative_density"
            if p["packing_fraction"] != 0.0 or p["relative_density"] != -1.0:
                raise ConfigError(
                    f"settle_friction = {p['settle_friction']:g} and {target} = {p[target]:g} are not "
                    "allowed together: a density target chooses the settling friction itself; give one of "
                    "them"
                )
            deposit = replace(deposit, settle_friction=p["settle_friction"])
        excitation = excitation_of(p)
        excitation_x = excitation_of({k: p[X_PREFIX + k] for k in MOTION_PARAMETERS}, X_PREFIX)
        numerics = Numerics(
            dt_fraction=p["dt_fraction"],
            dt_s=p["dt_s"],
            allow_unstable=p["allow_unstable"],
            threads=p["threads"],
            max_grains=p["max_grains"],
        )
        if p["record_probes"] and p["n_layers"] - 1 > MAX_PROBES:
            raise ConfigError(
                f"record_probes = true with n_layers = {p['n_layers']} is not allowed: expected n_layers <= "
                f"{MAX_PROBES + 1} (the SoilDeposit FMU has probe outputs for {MAX_PROBES} layer interfaces)"
            )
        outputs = Outputs(
            surface_band_diameters=p["surface_band_diameters"],
            probes=p["record_probes"],
            energy=p["record_energy"],
        )
        return cls(
            deposit=deposit,
            excitation=excitation,
            excitation_x=excitation_x,
            base_contact=p["base_contact"],
            numerics=numerics,
            outputs=outputs,
            packing_fraction_target=p["packing_fraction"],
            relative_density=p["relative_density"],
        )

    def dem_step_bound_s(self) -> float:
        """An upper bound of the DEM step [s] before any settling: the explicit dt_s, or
        dt_fraction of the contact period of the lightest grain pair on the stiffest layer's
        spring (the settled network's stability cap can only make the step smaller). For work
        estimates: n_grains x steps from this bound is a lower bound of a run's grain-steps."""
        if self.numerics.dt_s > 0:
            return self.numerics.dt_s
        dep = self.deposit
        if dep.mass_model == "sphere":
            masses = [4.0 / 3.0 * math.pi * L.radius_min_m**3 * L.density_kg_m3 for L in dep.layers]
        else:
            masses = [
                math.pi * L.radius_min_m**2 * dep.disk_thickness_m * L.density_kg_m3 for L in dep.layers
            ]
        k_max = max(L.k_n for L in dep.layers)
        return self.numerics.dt_fraction * 2.0 * math.pi * math.sqrt(0.5 * min(masses) / k_max)

    @property
    def horizontal(self) -> bool:
        """Whether the base moves horizontally (a horizontal excitation kind other than 'none')."""
        return self.excitation_x.kind != "none"

    @property
    def rough_base(self) -> bool:
        """Whether the grains on the base are fixed to it: 'rough', or 'auto' with a horizontal
        component (a flat plane lets the lowest grains roll and slip under shear: docs, the
        deposit in shear)."""
        return self.base_contact == "rough" or (self.base_contact == "auto" and self.horizontal)

    @property
    def tangential(self) -> bool:
        """Tangential springs and rotation are simulated only when some friction is nonzero."""
        return any(L.friction > 0.0 or L.rolling_friction > 0.0 for L in self.deposit.layers)

    @property
    def rolling(self) -> bool:
        """Rolling resistance is simulated only when some layer has a rolling friction."""
        return any(L.rolling_friction > 0.0 for L in self.deposit.layers)


BASE_CONTACTS = ("auto", "plane", "rough")


def excitation_of(p: dict, prefix: str = "") -> Excitation:
    """The Excitation of one axis from its parameters (the names of MOTION_PARAMETERS, already
    parsed; ``prefix`` names them in messages: 'x_' for the horizontal axis)."""
    kind = p["excitation_kind"]
    rec_t, rec_a = (), ()
    try:
        if kind == "record":
            rec_t, rec_a = read_record(
                p["record_file"],
                prefix + "record_file",
                scale=p["record_scale"],
                start_s=p["record_start_s"],
                end_s=p["record_end_s"],
                taper_s=p["record_taper_s"],
                baseline=p["record_baseline"],
            )
        elif kind in BROADBAND_KINDS:  # generated, then a record like any other (broadband.py)
            band = (p["band_low_hz"], p["band_high_hz"], p["signal_duration_s"])
            check_broadband(kind, p["amplitude"], *band, prefix=prefix)
            rec_t, rec_a = broadband_record(kind, p["amplitude"], *band, p["noise_seed"])
        return Excitation(
            kind=kind,
            amplitude=p["amplitude"],
            frequency_hz=p["frequency_hz"],
            ramp_cycles=p["ramp_cycles"],
            record_time_s=tuple(float(x) for x in rec_t),
            record_acceleration_m_s2=tuple(float(x) for x in rec_a),
            record_pad=p["record_pad"] or kind in BROADBAND_KINDS,  # they end at rest: zero after
        )
    except ConfigError as err:
        if not prefix or str(err).startswith(prefix):
            raise
        raise ConfigError(f"{prefix}{err}") from None


def check_density_target(packing_fraction_target: float, relative_density: float) -> None:
    """The density inputs' own ranges (0 and -1: not set); both set is refused."""
    crystal = math.pi / (2.0 * math.sqrt(3.0))  # hexagonal packing of equal disks
    pf_set, dr_set = packing_fraction_target != 0.0, relative_density != -1.0
    if pf_set and dr_set:
        raise ConfigError(
            f"packing_fraction = {packing_fraction_target:g} and relative_density = {relative_density:g} are "
            "not allowed together: give one of them"
        )
    if pf_set and not (finite(packing_fraction_target) and 0.0 < packing_fraction_target < crystal):
        raise ConfigError(
            f"packing_fraction = {packing_fraction_target!r} is not allowed: expected a 2D bulk area "
            "fraction "
            f"0 < phi < {crystal:.4f} (the hexagonal crystal's; 0 = not set)"
        )
    if dr_set and not (finite(relative_density) and 0.0 <= relative_density <= 1.0):
        raise ConfigError(
            f"relative_density = {relative_density!r} is not allowed: expected 0 <= D_r <= 1 (-1 = not set)"
        )


def apply_preset(deposit: Deposit, preset: str) -> Deposit:
    """Deposit with a dense / medium / loose preparation (see the module docstring): settled
    with that fraction of the smallest friction it is shaken with."""
    require("preset", preset, " | ".join(map(repr, PRESETS)), preset in PRESETS)
    shaking = min(L.friction for L in deposit.layers)
    return replace(deposit, settle_friction=PRESETS[preset] * shaking)


def scale_stiffness(layers: tuple[Layer, ...], scale: float) -> tuple[Layer, ...]:
    """The layers with k_n and k_s times ``scale`` (a softer or stiffer contact, said as such)."""
    if scale == 1.0:
        return layers
    return tuple(replace(L, k_n=L.k_n * scale, k_s=L.k_s * scale) for L in layers)


def estimated_memory_mb(n_grains: int) -> float:
    """Working memory of a deposit [MB]: grain arrays, two neighbour lists with history and
    the settling cache (0.4 kB per grain, measured by ``sandframe bench``)."""
    return 0.4e-3 * n_grains


# The SoilDeposit FMU's parameters: the adapter registers these, the scene checks its keys and
# types against them, and SoilConfig.from_parameters reads them. Ranges live in the dataclasses.
PARAMETERS = (
    Param("width_m", "real", default_of(Deposit, "width_m"), "width of the laterally periodic column [m]"),
    Param(
        "n_layers",
        "integer",
        default_of(default_layers, "n_layers"),
        "number of equal layers, bottom first [-]",
    ),
    Param(
        "n_grains",
        "integer",
        default_of(default_layers, "n_grains"),
        "grains in the deposit; their size is set so they fill deposit_height_m [-]",
    ),
    Param(
        "deposit_height_m",
        "real",
        default_of(default_layers, "height_m"),
        "target deposit height that sizes the grains [m]",
    ),
    Param(
        "preset",
        "string",
        "dense",
        "'dense', 'medium' or 'loose': how the sand was poured (settled with 0, 0.5 or 0.8 x the "
        "friction it is shaken with: each stands when shaken)",
    ),
    Param("density_kg_m3", "real", default_of(Layer, "density_kg_m3"), "grain density [kg/m3]"),
    Param(
        "k_n", "real", default_of(Layer, "k_n"), "normal contact stiffness [N/m] (before the preset's scale)"
    ),
    Param(
        "k_s",
        "real",
        default_of(Layer, "k_s"),
        "tangential contact stiffness [N/m] (before the preset's scale)",
    ),
    Param(
        "restitution",
        "real",
        default_of(Layer, "restitution"),
        "normal restitution coefficient e_n, 0 < e_n <= 1 [-]",
    ),
    Param(
        "friction",
        "real",
        default_of(Layer, "friction"),
        "dynamic friction coefficient mu_d >= 0 [-] (0 skips tangential work)",
    ),
    Param(
        "rolling_friction",
        "real",
        default_of(Layer, "rolling_friction"),
        "rolling resistance coefficient >= 0 [-] (0 = off)",
    ),
    Param(
        "stiffness_reference_radius_m",
        "real",
        0.0,
        "k_n, k_s are those of grains of this mean radius; other sizes get k x r / r_ref, so a "
        "grain-count refinement keeps the sand's density, modulus and wave velocity (sphere mass); "
        "0 = k as given [m]",
    ),
    Param(
        "stiffness_scale",
        "real",
        1.0,
        "multiplies k_n and k_s: a softer (or stiffer) contact, said as such (no preset changes it) [-]",
    ),
    Param(
        "mass_model",
        "string",
        default_of(Deposit, "mass_model"),
        "'sphere' (4/3 pi r^3 rho) or 'disk' (pi r^2 t rho)",
    ),
    Param(
        "disk_thickness_m",
        "real",
        default_of(Deposit, "disk_thickness_m"),
        "disk thickness t for mass_model='disk' [m]",
    ),
    Param(
        "gravity_m_s2",
        "real",
        default_of(Deposit, "gravity_m_s2"),
        "gravitational acceleration, 0 < g <= 100 [m/s2]",
    ),
    Param(
        "seed",
        "integer",
        default_of(Deposit, "seed"),
        "random seed of the deposit generation (the packing sample) [-]",
    ),
    Param(
        "settle_friction",
        "real",
        -1.0,
        "friction while the deposit settles (its preparation; 0 packs densest), -1 = the preset's [-]",
    ),
    Param(
        "packing_fraction",
        "real",
        default_of(SoilConfig, "packing_fraction_target"),
        "target bulk packing fraction (2D), reached by choosing the settling friction; 0 = not set [-]",
    ),
    Param(
        "relative_density",
        "real",
        default_of(SoilConfig, "relative_density"),
        "target relative density D_r between the loosest and densest preparation; -1 = not set [-]",
    ),
    Param(
        "excitation_kind",
        "string",
        default_of(Excitation, "kind"),
        "'displacement' | 'velocity' | 'acceleration' (A sin 2 pi f t), 'record', 'white_noise', "
        "'sweep', 'input', 'none'",
    ),
    Param(
        "amplitude",
        "real",
        default_of(Excitation, "amplitude"),
        "amplitude A: white_noise RMS, sweep peak, in m/s2; harmonic [m, m/s or m/s2 by excitation_kind]",
    ),
    Param("frequency_hz", "real", default_of(Excitation, "frequency_hz"), "harmonic frequency f [Hz]"),
    Param(
        "ramp_cycles",
        "integer",
        default_of(Excitation, "ramp_cycles"),
        "cosine ramp of the amplitude over this many cycles, 0 = impulsive start",
    ),
    Param(
        "record_file", "string", "", "record for 'record': PEER .AT2 (g) or two columns time, acceleration"
    ),
    Param("record_scale", "real", 1.0, "factor on the record's accelerations [-]"),
    Param(
        "band_low_hz",
        "real",
        DEFAULT_BAND_HZ[0],
        "white_noise: lowest frequency; sweep: start frequency [Hz]",
    ),
    Param(
        "band_high_hz",
        "real",
        DEFAULT_BAND_HZ[1],
        "white_noise: highest frequency; sweep: end frequency [Hz]",
    ),
    Param("noise_seed", "integer", 1, "white_noise: random seed of the signal [-]"),
    Param(
        "signal_duration_s", "real", 1.0, "white_noise / sweep: length, tapers included; zero after it [s]"
    ),
    Param("record_start_s", "real", 0.0, "start of the record window, its new t = 0 [s]"),
    Param("record_end_s", "real", 0.0, "end of the record window, 0 = the record's end [s]"),
    Param("record_taper_s", "real", 0.0, "cosine taper at each end of the record window, 0 = none [s]"),
    Param(
        "record_baseline",
        "boolean",
        False,
        "baseline-correct the record window (remove the displacement drift of its start from rest)",
    ),
    Param(
        "record_pad",
        "boolean",
        default_of(Excitation, "record_pad"),
        "zero acceleration where the record does not reach (default: a step beyond it is refused)",
    ),
    Param(
        "dt_fraction",
        "real",
        default_of(Numerics, "dt_fraction"),
        "automatic DEM step as a fraction of the shortest contact period [-]",
    ),
    Param("dt_s", "real", default_of(Numerics, "dt_s"), "explicit DEM step [s], 0 = automatic"),
    Param(
        "allow_unstable",
        "boolean",
        default_of(Numerics, "allow_unstable"),
        "allow dt_s above the stability limit (instability is then stopped)",
    ),
    Param(
        "threads",
        "integer",
        default_of(Numerics, "threads"),
        "force-pass threads, 0 = automatic (1 or 2, whichever is faster now, the same bits) [-]",
    ),
    Param(
        "max_grains",
        "integer",
        default_of(Numerics, "max_grains"),
        "largest deposit accepted (work and memory bound) [-]",
    ),
    Param(
        "surface_band_diameters",
        "real",
        default_of(Outputs, "surface_band_diameters"),
        "surface band thickness in mean grain diameters [-]",
    ),
    Param(
        "record_energy",
        "boolean",
        default_of(Outputs, "energy"),
        "compute the kinetic energy output each step",
    ),
    Param(
        "record_probes",
        "boolean",
        default_of(Outputs, "probes"),
        "measure a band at each layer interface: the probe outputs (the depth profile)",
    ),
)

# The parameters of one axis's base motion (excitation_of reads them): the vertical axis's as
# named, the horizontal's with X_PREFIX, generated from them (one table: the same kinds, ranges
# and defaults, but the kind 'none').
MOTION_PARAMETERS = (
    "excitation_kind", "amplitude", "frequency_hz", "ramp_cycles", "record_file", "record_scale",
    "band_low_hz", "band_high_hz", "noise_seed", "signal_duration_s", "record_start_s", "record_end_s",
    "record_taper_s", "record_baseline", "record_pad",
)  # fmt: skip
X_PREFIX = "x_"


def _horizontal(param: Param) -> Param:
    text = param.description
    if param.name == "excitation_kind":
        return replace(
            param,
            name=X_PREFIX + param.name,
            default="none",
            description="horizontal (x) base motion: " + text + "; 'none' (default): vertical only",
        )
    return replace(param, name=X_PREFIX + param.name, description="horizontal (x) base motion: " + text)


PARAMETERS = (
    *PARAMETERS,
    *(_horizontal(q) for q in PARAMETERS if q.name in MOTION_PARAMETERS),
    Param(
        "base_contact",
        "string",
        default_of(SoilConfig, "base_contact"),
        "'plane' (flat frictional base), 'rough' (the grains resting on it fixed to it) or 'auto' "
        "(rough with a horizontal motion, else plane)",
    ),
)

# At most this many DEM steps in one communication step (the frame caps its Newmark sub-steps
# at 1e5): about 40 s of the paper's 4000-grain deposit, and a step that long cannot be stopped.
MAX_DEM_STEPS_PER_STEP = 1_000_000

# Probe outputs of the FMU: FMI 2.0 fixes the variable count, so there are MAX_PROBES of each
# (interface k = 1 is the lowest); those beyond the deposit's n_layers - 1 interfaces stay 0.
MAX_PROBES = 9
PROBE_OUTPUTS = tuple(
    (f"probe{k}_{q}", text.format(k=k))
    for k in range(1, MAX_PROBES + 1)
    for q, text in (
        ("acceleration", "mean vertical acceleration over the last step of the band at interface {k} [m/s2]"),
        ("displacement", "mean vertical displacement of the band at interface {k} from settling [m]"),
        ("acceleration_x", "mean horizontal acceleration over the last step of the band at interface {k} "
         "[m/s2]"),
        ("displacement_x", "mean horizontal displacement of the band at interface {k} from settling [m]"),
    )
)  # fmt: skip


# The SoilDeposit FMU's outputs, in modelDescription order: SoilModel sets an attribute of each
# name after every step (and checks them finite); the adapter registers them.
OUTPUTS = (
    ("surface_acceleration", "mean vertical acceleration of the surface band over the last step [m/s2]"),
    ("surface_velocity", "mean vertical velocity of the surface band [m/s]"),
    ("surface_displacement", "mean vertical displacement of the surface band from its settled height [m]"),
    ("bedrock_acceleration", "bedrock vertical acceleration, mean over the last step [m/s2]"),
    ("bedrock_velocity", "bedrock vertical velocity [m/s]"),
    ("bedrock_displacement", "bedrock vertical displacement [m]"),
    ("base_force", "mean normal force of the grains on the bedrock over the last step [N]"),
    ("max_overlap_ratio", "largest contact overlap / grain radius during the last step [-] (health)"),
    ("kinetic_energy", "kinetic energy of the grains [J] (0 unless record_energy)"),
    ("surface_acceleration_x", "mean horizontal acceleration of the surface band over the last step [m/s2]"),
    ("surface_velocity_x", "mean horizontal velocity of the surface band [m/s]"),
    ("surface_displacement_x", "mean horizontal displacement of the surface band from its settled place [m]"),
    ("base_acceleration_x", "the base's (bedrock's) horizontal acceleration, mean over the last step [m/s2]"),
    ("base_velocity_x", "the base's (bedrock's) horizontal velocity [m/s]"),
    ("base_displacement_x", "the base's (bedrock's) horizontal displacement [m]"),
    (
        "base_slip_x",
        "base slip: mean horizontal displacement of the lowest free grains (those that rested "
        "on the base, or on its fixed grains) against the base since settling [m]",
    ),
)
# The outputs a vertical-only run leaves at 0 (a run records them with a horizontal component).
HORIZONTAL_OUTPUTS = tuple(name for name, _ in OUTPUTS if name.endswith("_x"))
