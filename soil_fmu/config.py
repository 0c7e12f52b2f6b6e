"""Frozen, validated configuration of the soil deposit (SI units throughout).

Defaults follow the paper's Table 1 and ``shared/paper/MODEL.md``: grain density
2600 kg/m3, k_n = 1.2e6 N/m, k_s = 9.6e5 N/m, 4000 grains in four layers filling
about 1.9 m; e_n = 0.5, mu_d = 0.5; radii uniform in [0.8, 1.2] x mean; a laterally
periodic column 1.0 m wide; sphere mass (4/3) pi r^3 rho unless ``mass_model='disk'``.

Presets (Fig. 11 has no numbers, these are ours): the packing density is set by the
friction used while the deposit settles (frictionless settling packs densest), and the
contact stiffness is scaled (looser sand, softer contacts):

    preset   settling friction   k_n, k_s scale
    dense    0.0                 1.0
    medium   0.3                 0.6
    loose    0.8                 0.3
"""

import math
from dataclasses import dataclass, field, replace

from frame_fmu.errors import ConfigError, finite, require, require_nonnegative, require_positive

TABLE1_DENSITY = 2600.0
TABLE1_KN = 1.2e6
TABLE1_KS = 9.6e5
PARALLEL_MIN_GRAINS = 2000  # below this one thread was as fast (benchmarks/bench_dem.py)
ASSUMED_PACKING_FRACTION = 0.82  # 2D random dense packing, used only to size the default grains

PRESETS = {
    "dense": {"settle_friction": 0.0, "stiffness_scale": 1.0},
    "medium": {"settle_friction": 0.3, "stiffness_scale": 0.6},
    "loose": {"settle_friction": 0.8, "stiffness_scale": 0.3},
}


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
            "layer.n_grains",
            self.n_grains,
            "an integer >= 1",
            isinstance(self.n_grains, int) and self.n_grains >= 1,
        )
        require_positive("layer.radius_min_m", self.radius_min_m)
        require(
            "layer.radius_max_m",
            self.radius_max_m,
            f">= radius_min_m = {self.radius_min_m}",
            finite(self.radius_max_m) and self.radius_max_m >= self.radius_min_m,
        )
        require_positive("layer.density_kg_m3", self.density_kg_m3)
        require_positive("layer.k_n", self.k_n)
        require_nonnegative("layer.k_s", self.k_s)
        require(
            "layer.restitution",
            self.restitution,
            "0 < e_n <= 1",
            finite(self.restitution) and 0.0 < self.restitution <= 1.0,
        )
        require_nonnegative("layer.friction", self.friction)
        require_nonnegative("layer.rolling_friction", self.rolling_friction)


def default_layers(
    n_layers: int = 4, n_grains: int = 4000, height_m: float = 1.9, width_m: float = 1.0, **overrides
) -> tuple[Layer, ...]:
    """Equal layers whose mean radius makes ``n_grains`` fill ``height_m`` at ``width_m``."""
    require("n_layers", n_layers, "an integer >= 1", isinstance(n_layers, int) and n_layers >= 1)
    require("n_grains", n_grains, f"an integer >= n_layers = {n_layers}", n_grains >= n_layers)
    require_positive("height_m", height_m)
    require_positive("width_m", width_m)
    mean_r2_factor = 1.0 + 0.4**2 / 12.0  # E[r^2] / rbar^2 for r uniform in [0.8, 1.2] rbar
    rbar = math.sqrt(width_m * height_m * ASSUMED_PACKING_FRACTION / (n_grains * math.pi * mean_r2_factor))
    per = [n_grains // n_layers + (1 if k < n_grains % n_layers else 0) for k in range(n_layers)]
    return tuple(
        Layer(n_grains=p, radius_min_m=0.8 * rbar, radius_max_m=1.2 * rbar, **overrides) for p in per
    )


@dataclass(frozen=True, kw_only=True)
class Excitation:
    """Prescribed vertical bedrock motion.

    kind: 'displacement' (y = A sin 2 pi f t, A in m), 'velocity' (v = A sin, A in m/s),
    'acceleration' (a = A sin, A in m/s2), 'record' (``record_time_s``,
    ``record_acceleration_m_s2``, linear between samples, zero after the end), 'input'
    (the acceleration is given each communication step, e.g. by the FMU input), or 'none'.
    Harmonic kinds start from the closed form at t = 0: a displacement A sin starts with
    the base velocity A 2 pi f (an impulsive start, as the paper's formula implies).
    """

    kind: str = "displacement"
    amplitude: float = 4e-4
    frequency_hz: float = 20.0
    record_time_s: tuple[float, ...] = ()
    record_acceleration_m_s2: tuple[float, ...] = ()

    def __post_init__(self):
        kinds = ("displacement", "velocity", "acceleration", "record", "input", "none")
        require("excitation.kind", self.kind, " | ".join(kinds), self.kind in kinds)
        require("excitation.amplitude", self.amplitude, "a finite number", finite(self.amplitude))
        require_positive("excitation.frequency_hz", self.frequency_hz)
        if self.kind == "record":
            t, a = self.record_time_s, self.record_acceleration_m_s2
            require(
                "excitation.record",
                len(t),
                "at least 2 samples and as many times as values",
                len(t) >= 2 and len(t) == len(a),
            )
            for k, v in enumerate(a):
                if not finite(v):
                    raise ConfigError(
                        f"excitation.record_acceleration_m_s2[{k}] = {float(v)!r} is not allowed: "
                        f"expected a finite number (sample {k} at t = {float(t[k])!r} s)"
                    )
            for k in range(1, len(t)):
                if not (finite(t[k]) and t[k] > t[k - 1]):
                    raise ConfigError(
                        f"excitation.record_time_s[{k}] = {t[k]!r} is not allowed: "
                        f"expected increasing finite times (previous {t[k - 1]!r})"
                    )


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
        require_positive("deposit.width_m", self.width_m)
        require("deposit.layers", len(self.layers), "at least one layer", len(self.layers) >= 1)
        require(
            "deposit.mass_model", self.mass_model, "'sphere' or 'disk'", self.mass_model in ("sphere", "disk")
        )
        require_positive("deposit.disk_thickness_m", self.disk_thickness_m)
        require_nonnegative("deposit.gravity_m_s2", self.gravity_m_s2)
        require_nonnegative("deposit.settle_friction", self.settle_friction)
        require_positive("deposit.settle_ke_ratio", self.settle_ke_ratio)
        dmax = 2.0 * max(layer.radius_max_m for layer in self.layers)
        require(
            "deposit.width_m",
            self.width_m,
            f">= 2 grain diameters = {2 * dmax:.6g} m (the periodic column must hold a grain "
            "and its image apart)",
            self.width_m >= 2.0 * dmax,
        )

    @property
    def n_grains(self) -> int:
        return sum(layer.n_grains for layer in self.layers)

    @property
    def mean_radius_m(self) -> float:
        return sum(0.5 * (L.radius_min_m + L.radius_max_m) * L.n_grains for L in self.layers) / self.n_grains


@dataclass(frozen=True, kw_only=True)
class Numerics:
    """Time step and health limits.

    ``dt_fraction``: automatic step as a fraction of the shortest contact period
    T_c = 2 pi sqrt(m_eff,min / k_n,max) (default 1/50: ~25 steps per collision).
    ``dt_s``: an explicit step instead (0 = automatic); above the stability limit it is
    refused unless ``allow_unstable`` (then instability is detected and stopped).
    ``skin_ratio``: Verlet skin as a fraction of the mean radius.
    ``max_overlap_ratio``: overlap / radius that stops a run as unstable.
    ``threads``: force-pass threads; 0 = automatic (numba's thread count for deposits of
    ``PARALLEL_MIN_GRAINS`` grains or more, else 1). Results depend on the thread count at
    round-off level (the force sums are added in another order).
    """

    dt_fraction: float = 0.02
    dt_s: float = 0.0
    allow_unstable: bool = False
    skin_ratio: float = 0.3
    max_overlap_ratio: float = 0.5
    threads: int = 0

    def __post_init__(self):
        require(
            "numerics.dt_fraction",
            self.dt_fraction,
            "0 < dt_fraction <= 0.3",
            finite(self.dt_fraction) and 0.0 < self.dt_fraction <= 0.3,
        )
        require_nonnegative("numerics.dt_s", self.dt_s)
        require_positive("numerics.skin_ratio", self.skin_ratio)
        require_positive("numerics.max_overlap_ratio", self.max_overlap_ratio)
        require(
            "numerics.threads",
            self.threads,
            "an integer >= 0 (0 = automatic)",
            isinstance(self.threads, int) and self.threads >= 0,
        )


@dataclass(frozen=True, kw_only=True)
class Outputs:
    """What the soil model measures. ``surface_band_diameters``: the surface band is the
    grains whose top lies within this many mean diameters of the free surface after
    settling. ``probes``: mean acceleration of a band one mean diameter thick at each layer
    interface. ``energy``: kinetic energy each step (costs an O(N) pass)."""

    surface_band_diameters: float = 2.0
    probes: bool = False
    energy: bool = False

    def __post_init__(self):
        require_positive("outputs.surface_band_diameters", self.surface_band_diameters)


@dataclass(frozen=True, kw_only=True)
class SoilConfig:
    deposit: Deposit = field(default_factory=Deposit)
    excitation: Excitation = field(default_factory=Excitation)
    numerics: Numerics = field(default_factory=Numerics)
    outputs: Outputs = field(default_factory=Outputs)

    @property
    def tangential(self) -> bool:
        """Tangential springs and rotation are simulated only when some friction is nonzero."""
        return any(L.friction > 0.0 or L.rolling_friction > 0.0 for L in self.deposit.layers)

    @property
    def rolling(self) -> bool:
        return any(L.rolling_friction > 0.0 for L in self.deposit.layers)


def apply_preset(deposit: Deposit, preset: str) -> Deposit:
    """Deposit with a dense / medium / loose preset applied (see the module docstring)."""
    require("preset", preset, " | ".join(PRESETS), preset in PRESETS)
    p = PRESETS[preset]
    s = p["stiffness_scale"]
    layers = tuple(replace(L, k_n=L.k_n * s, k_s=L.k_s * s) for L in deposit.layers)
    return replace(deposit, layers=layers, settle_friction=p["settle_friction"])


def read_record(path) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(time [s], acceleration [m/s2]) from a text file of two columns (comma or blank
    separated, '#' comments). A non-finite sample is refused with its index."""
    import numpy as np

    try:
        data = np.genfromtxt(
            path, delimiter=None if not str(path).endswith(".csv") else ",", comments="#", dtype=float
        )
    except OSError as err:
        raise ConfigError(f"excitation.record_file = {str(path)!r} is not allowed: {err}") from err
    data = np.atleast_2d(data)
    if data.shape[1] < 2:
        raise ConfigError(
            f"excitation.record_file = {str(path)!r} is not allowed: expected two columns "
            "(time [s], acceleration [m/s2])"
        )
    t, a = data[:, 0], data[:, 1]
    if np.isnan(t[0]) and np.isnan(a[0]):  # a header line
        t, a = t[1:], a[1:]
    return tuple(float(x) for x in t), tuple(float(x) for x in a)
