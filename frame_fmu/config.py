"""Frozen, validated configuration of the structure (SI units throughout).

Defaults are the paper's: a 0.60 x 0.60 m concrete section, E = 32 164 195.1 kN/m2,
a 3 m column, and the four-storey frame of example 2 (95 t, 90 t, 90 t, 90 t,
h = 3 m, two columns per storey). What the paper leaves open follows
``shared/paper/MODEL.md``: Poisson's ratio 0.2, concrete density 2500 kg/m3,
5 % damping on modes 1 and 2.
"""

from dataclasses import dataclass, field

from .crack import check_depth_ratio
from .errors import ConfigError, finite, require, require_nonnegative, require_positive

PAPER_YOUNGS_MODULUS_PA = 32_164_195.1e3


@dataclass(frozen=True, kw_only=True)
class Section:
    """Rectangular column section; ``depth_m`` is the crack's h in eq (8)."""

    width_m: float = 0.60
    depth_m: float = 0.60
    youngs_modulus_pa: float = PAPER_YOUNGS_MODULUS_PA
    poisson: float = 0.2

    def __post_init__(self):
        require_positive("width_m", self.width_m)
        require_positive("depth_m", self.depth_m)
        require_positive("youngs_modulus_pa", self.youngs_modulus_pa)
        require(
            "poisson", self.poisson, "0 <= poisson < 0.5", finite(self.poisson) and 0.0 <= self.poisson < 0.5
        )

    @property
    def area_m2(self) -> float:
        return self.width_m * self.depth_m


@dataclass(frozen=True, kw_only=True)
class Crack:
    """A crack in a column element, placed by element index (0 = at the clamped
    base) or by height along the column [m] (the element containing it)."""

    depth_ratio: float
    element: int | None = None
    height_m: float | None = None

    def __post_init__(self):
        check_depth_ratio("crack.depth_ratio", self.depth_ratio)
        if (self.element is None) == (self.height_m is None):
            raise ConfigError(
                f"crack: give exactly one of element or height_m "
                f"(got element={self.element!r}, height_m={self.height_m!r})"
            )
        if self.element is not None:
            require("crack.element", self.element, "an integer >= 0", int(self.element) >= 0)
        if self.height_m is not None:
            require_nonnegative("crack.height_m", self.height_m)


@dataclass(frozen=True, kw_only=True)
class ColumnConfig:
    """Clamped-free column discretised in ``n_elements`` axial springs, k = N E A / L,
    with a lumped mass m/N at each free node (eq 15), m = rho A L."""

    length_m: float = 3.0
    section: Section = field(default_factory=Section)
    density_kg_m3: float = 2500.0
    n_elements: int = 10
    cracks: tuple[Crack, ...] = ()
    top_mass_kg: float = 0.0

    def __post_init__(self):
        require_positive("length_m", self.length_m)
        require_positive("density_kg_m3", self.density_kg_m3)
        require(
            "n_elements",
            self.n_elements,
            "an integer in [1, 2000]",
            isinstance(self.n_elements, int) and 1 <= self.n_elements <= 2000,
        )
        require_nonnegative("top_mass_kg", self.top_mass_kg)
        for crack in self.cracks:
            if crack.element is not None:
                require(
                    "crack.element",
                    crack.element,
                    f"0 <= element < n_elements = {self.n_elements}",
                    crack.element < self.n_elements,
                )
            else:
                require(
                    "crack.height_m",
                    crack.height_m,
                    f"0 <= height_m <= length_m = {self.length_m}",
                    crack.height_m <= self.length_m,
                )

    def crack_element_index(self, crack: Crack) -> int:
        if crack.element is not None:
            return int(crack.element)
        le = self.length_m / self.n_elements
        return min(int(crack.height_m / le), self.n_elements - 1)


@dataclass(frozen=True, kw_only=True)
class Storey:
    """One storey of a planar frame: its columns act axially in parallel."""

    height_m: float = 3.0
    floor_mass_kg: float = 90_000.0
    n_columns: int = 2
    section: Section = field(default_factory=Section)
    crack_depth_ratio: float = 0.0

    def __post_init__(self):
        require_positive("storey.height_m", self.height_m)
        require_positive("storey.floor_mass_kg", self.floor_mass_kg)
        require(
            "storey.n_columns",
            self.n_columns,
            "an integer >= 1",
            isinstance(self.n_columns, int) and self.n_columns >= 1,
        )
        check_depth_ratio("storey.crack_depth_ratio", self.crack_depth_ratio)


def paper_storeys(crack_depth_ratio: float = 0.0) -> tuple[Storey, ...]:
    """The paper's four-storey frame (example 2)."""
    masses = (95_000.0, 90_000.0, 90_000.0, 90_000.0)
    return tuple(Storey(floor_mass_kg=m, crack_depth_ratio=crack_depth_ratio) for m in masses)


@dataclass(frozen=True, kw_only=True)
class FrameConfig:
    storeys: tuple[Storey, ...] = field(default_factory=paper_storeys)

    def __post_init__(self):
        require("storeys", len(self.storeys), "at least one storey", len(self.storeys) >= 1)


@dataclass(frozen=True, kw_only=True)
class Damping:
    """Rayleigh damping C = beta_mass M + beta_stiffness K (of the damaged structure).

    ``kind='modal'``: coefficients chosen so modes ``mode_i`` and ``mode_j`` (1-based)
    have ``ratio``; ``kind='rayleigh'``: ``beta_mass_1_s`` [1/s] and
    ``beta_stiffness_s`` [s] given directly; ``kind='none'``: undamped.
    """

    kind: str = "modal"
    ratio: float = 0.05
    mode_i: int = 1
    mode_j: int = 2
    beta_mass_1_s: float = 0.0
    beta_stiffness_s: float = 0.0

    def __post_init__(self):
        require(
            "damping.kind",
            self.kind,
            "'modal', 'rayleigh' or 'none'",
            self.kind in ("modal", "rayleigh", "none"),
        )
        require("damping.ratio", self.ratio, "0 <= ratio < 1", finite(self.ratio) and 0 <= self.ratio < 1)
        require("damping.mode_i", self.mode_i, "an integer >= 1", int(self.mode_i) >= 1)
        require("damping.mode_j", self.mode_j, "an integer >= 1", int(self.mode_j) >= 1)
        require_nonnegative("damping.beta_mass_1_s", self.beta_mass_1_s)
        require_nonnegative("damping.beta_stiffness_s", self.beta_stiffness_s)


@dataclass(frozen=True, kw_only=True)
class StructureConfig:
    """What the frame FMU simulates: a column or a frame, its damping and the
    largest internal Newmark step (0 = one step per communication step)."""

    kind: str = "frame"
    column: ColumnConfig = field(default_factory=ColumnConfig)
    frame: FrameConfig = field(default_factory=FrameConfig)
    damping: Damping = field(default_factory=Damping)
    max_step_s: float = 0.0

    def __post_init__(self):
        require("structure.kind", self.kind, "'column' or 'frame'", self.kind in ("column", "frame"))
        require_nonnegative("max_step_s", self.max_step_s)
