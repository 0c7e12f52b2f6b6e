"""Frozen, validated configuration of the structure (SI units throughout).

Defaults are the paper's: a 0.60 x 0.60 m concrete section, E = 32 164 195.1 kN/m2,
a 3 m column, and the four-storey frame of example 2 (95 t, 90 t, 90 t, 90 t,
h = 3 m, two columns per storey). What the paper leaves open follows
the documentation's model page (docs/model.md): Poisson's ratio 0.2, concrete density 2500 kg/m3,
5 % damping on modes 1 and 2.
"""

import math
from dataclasses import dataclass, field

from sandframe_common.errors import (
    ConfigError,
    finite,
    require,
    require_int_range,
    require_nonnegative,
    require_range,
)
from sandframe_common.params import Param, default_of, parse

from .crack import check_depth_ratio
from .sway import check_bending_depth_ratio, check_form

PAPER_YOUNGS_MODULUS_PA = 32_164_195.1e3


@dataclass(frozen=True, kw_only=True)
class Section:
    """Rectangular column section; ``depth_m`` is the crack's h in eq (8)."""

    width_m: float = 0.60
    depth_m: float = 0.60
    youngs_modulus_pa: float = PAPER_YOUNGS_MODULUS_PA
    poisson: float = 0.2

    def __post_init__(self):
        # Bounds keep every derived number (k, frequencies, the Newmark matrices) finite.
        require_range("section_width_m", self.width_m, 0.0, 100.0, "m", lo_open=True)
        require_range("section_depth_m", self.depth_m, 0.0, 100.0, "m", lo_open=True)
        require_range("youngs_modulus_pa", self.youngs_modulus_pa, 1e3, 1e13, "Pa")
        require(
            "poisson", self.poisson, "0 <= poisson < 0.5", finite(self.poisson) and 0.0 <= self.poisson < 0.5
        )

    @property
    def area_m2(self) -> float:
        """Section area [m2]."""
        return self.width_m * self.depth_m

    @property
    def second_moment_m4(self) -> float:
        """Second moment of area for bending in the sway direction, b d^3 / 12 [m4] (the
        crack's depth d is measured in that direction)."""
        return self.width_m * self.depth_m**3 / 12.0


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
        require_range("column_length_m", self.length_m, 0.0, 1e4, "m", lo_open=True)
        require_range("column_density_kg_m3", self.density_kg_m3, 1.0, 1e5, "kg/m3")
        require(
            "column_elements",
            self.n_elements,
            "an integer in [1, 2000]",
            isinstance(self.n_elements, int) and 1 <= self.n_elements <= 2000,
        )
        require_range("column_top_mass_kg", self.top_mass_kg, 0.0, 1e10, "kg")
        for crack in self.cracks:
            if crack.element is not None:
                require(
                    "column_crack_element",
                    crack.element,
                    f"0 <= element < column_elements = {self.n_elements}",
                    crack.element < self.n_elements,
                )
            else:
                require(
                    "crack.height_m",
                    crack.height_m,
                    f"0 <= height_m <= length_m = {self.length_m}",
                    crack.height_m <= self.length_m,
                )

    def crack_height_m(self, crack: Crack) -> float:
        """Where a crack sits along the column in bending [m]: its height_m, or the lower end
        of its element (element 0: the clamped base, where the sway moment is largest)."""
        if crack.height_m is not None:
            return float(crack.height_m)
        return self.length_m * int(crack.element) / self.n_elements

    def crack_element_index(self, crack: Crack) -> int:
        """Index of the cracked element (0 = at the clamped base)."""
        if crack.element is not None:
            return int(crack.element)
        le = self.length_m / self.n_elements
        return min(int(crack.height_m / le), self.n_elements - 1)


@dataclass(frozen=True, kw_only=True)
class Storey:
    """One storey of a planar frame: its columns act in parallel, axially and in sway (fixed-fixed
    under rigid floors). Each column has a crack of ``crack_depth_ratio`` at ``crack_position``
    along it (xi: 0 = base, 1 = top); the position matters in sway only."""

    height_m: float = 3.0
    floor_mass_kg: float = 90_000.0
    n_columns: int = 2
    section: Section = field(default_factory=Section)
    crack_depth_ratio: float = 0.0
    crack_position: float = 0.0

    def __post_init__(self):
        require_range("storey_heights_m", self.height_m, 0.01, 1e3, "m")
        require_range("floor_masses_kg", self.floor_mass_kg, 1e-3, 1e10, "kg")
        require(
            "columns_per_storey",
            self.n_columns,
            "an integer >= 1",
            isinstance(self.n_columns, int) and self.n_columns >= 1,
        )
        check_depth_ratio("storey_crack_depth_ratios", self.crack_depth_ratio)
        require_range("storey_crack_positions", self.crack_position, 0.0, 1.0, "(xi along the column)")


def paper_storeys(crack_depth_ratio: float = 0.0) -> tuple[Storey, ...]:
    """The paper's four-storey frame (example 2)."""
    masses = (95_000.0, 90_000.0, 90_000.0, 90_000.0)
    return tuple(Storey(floor_mass_kg=m, crack_depth_ratio=crack_depth_ratio) for m in masses)


@dataclass(frozen=True, kw_only=True)
class FrameConfig:
    """The lumped-mass frame: its storeys, bottom first."""

    storeys: tuple[Storey, ...] = field(default_factory=paper_storeys)

    def __post_init__(self):
        require(
            "storey_heights_m",
            len(self.storeys),
            "between 1 and 1000 storeys",
            1 <= len(self.storeys) <= 1000,
        )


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
            "damping_kind",
            self.kind,
            "'modal', 'rayleigh' or 'none'",
            self.kind in ("modal", "rayleigh", "none"),
        )
        require("damping_ratio", self.ratio, "0 <= ratio < 1", finite(self.ratio) and 0 <= self.ratio < 1)
        require_int_range("damping_mode_i", self.mode_i, 1, 2000)
        require_int_range("damping_mode_j", self.mode_j, 1, 2000)
        require_range("rayleigh_beta_mass_1_s", self.beta_mass_1_s, 0.0, 1e6, "1/s")
        require_range("rayleigh_beta_stiffness_s", self.beta_stiffness_s, 0.0, 1.0, "s")


@dataclass(frozen=True, kw_only=True)
class StructureConfig:
    """What the frame FMU simulates: a column or a frame, its damping and the
    largest internal Newmark step (0 = one step per communication step)."""

    kind: str = "frame"
    column: ColumnConfig = field(default_factory=ColumnConfig)
    frame: FrameConfig = field(default_factory=FrameConfig)
    damping: Damping = field(default_factory=Damping)
    max_step_s: float = 0.0
    crack_form: str = "ostachowicz"  # the crack's compliance in bending (frame_fmu.sway)

    def __post_init__(self):
        require("structure_kind", self.kind, "'column' or 'frame'", self.kind in ("column", "frame"))
        check_form("crack_compliance_form", self.crack_form)
        require(
            "max_internal_step_s",
            self.max_step_s,
            f"0 (one Newmark step per doStep) or a step in [{MIN_INTERNAL_STEP_S:g}, 10] s",
            finite(self.max_step_s)
            and (self.max_step_s == 0.0 or MIN_INTERNAL_STEP_S <= self.max_step_s <= 10.0),
        )

    def sway_refusal(self) -> str | None:
        """Why this structure cannot sway (a crack deeper than the bending compliance allows),
        or None. The axial model runs regardless."""
        if self.kind == "column":
            depths = [("column_crack_depth_ratio", c.depth_ratio) for c in self.column.cracks]
        else:
            depths = [("storey_crack_depth_ratios", s.crack_depth_ratio) for s in self.frame.storeys]
        for name, r in depths:
            try:
                check_bending_depth_ratio(name, r)
            except ConfigError as err:
                return str(err)
        return None

    def substeps(self, h: float) -> int:
        """Newmark steps in a communication step of ``h`` [s]; at most MAX_SUBSTEPS."""
        import math

        n = 1 if self.max_step_s <= 0.0 else max(1, math.ceil(h / self.max_step_s - 1e-9))
        if n > MAX_SUBSTEPS:
            raise ConfigError(
                f"max_internal_step_s = {self.max_step_s!r} is not allowed with a communication step of "
                f"{h:g} s: it asks for {n} Newmark steps per step; expected at most {MAX_SUBSTEPS}"
            )
        return n

    @classmethod
    def from_parameters(cls, mapping: dict) -> "StructureConfig":
        """The config from CrackedFrame parameters (names of :data:`PARAMETERS`; missing ones
        take their defaults). Raises ConfigError naming the parameter, value and range."""
        p = parse(PARAMETERS, mapping)
        section = Section(
            width_m=p["section_width_m"],
            depth_m=p["section_depth_m"],
            youngs_modulus_pa=p["youngs_modulus_pa"],
            poisson=p["poisson"],
        )
        cracks = ()
        crack_height = p["column_crack_height_m"]
        require(
            "column_crack_height_m",
            crack_height,
            f"-1 (at the lower end of column_crack_element) or 0 <= height <= column_length_m = "
            f"{p['column_length_m']!r} m",
            crack_height == -1.0 or (finite(crack_height) and 0.0 <= crack_height <= p["column_length_m"]),
        )
        if p["column_crack_depth_ratio"] != 0.0:
            place = (
                {"element": p["column_crack_element"]} if crack_height == -1.0 else {"height_m": crack_height}
            )
            cracks = (Crack(depth_ratio=p["column_crack_depth_ratio"], **place),)
        column = ColumnConfig(
            length_m=p["column_length_m"],
            section=section,
            density_kg_m3=p["column_density_kg_m3"],
            n_elements=p["column_elements"],
            cracks=cracks,
            top_mass_kg=p["column_top_mass_kg"],
        )
        heights, masses, ratios = p["storey_heights_m"], p["floor_masses_kg"], p["storey_crack_depth_ratios"]
        require(
            "floor_masses_kg",
            list(masses),
            f"{len(heights)} values, one per storey_heights_m entry",
            len(masses) == len(heights),
        )
        if len(ratios) == 1:
            ratios = ratios * len(heights)
        require(
            "storey_crack_depth_ratios",
            list(ratios),
            f"1 or {len(heights)} values (one per storey)",
            len(ratios) == len(heights),
        )
        positions = p["storey_crack_positions"]
        if len(positions) == 1:
            positions = positions * len(heights)
        require(
            "storey_crack_positions",
            list(positions),
            f"1 or {len(heights)} values (one per storey)",
            len(positions) == len(heights),
        )
        storeys = tuple(
            Storey(
                height_m=h,
                floor_mass_kg=m,
                n_columns=p["columns_per_storey"],
                section=section,
                crack_depth_ratio=r,
                crack_position=xi,
            )
            for h, m, r, xi in zip(heights, masses, ratios, positions, strict=True)
        )
        damping = Damping(
            kind=p["damping_kind"],
            ratio=p["damping_ratio"],
            mode_i=p["damping_mode_i"],
            mode_j=p["damping_mode_j"],
            beta_mass_1_s=p["rayleigh_beta_mass_1_s"],
            beta_stiffness_s=p["rayleigh_beta_stiffness_s"],
        )
        return cls(
            kind=p["structure_kind"],
            column=column,
            frame=FrameConfig(storeys=storeys),
            damping=damping,
            max_step_s=p["max_internal_step_s"],
            crack_form=p["crack_compliance_form"],
        )


MIN_INTERNAL_STEP_S = 1e-7
MAX_SUBSTEPS = 100_000  # Newmark steps per doStep (about 1 s of work for the paper's frame)

# The CrackedFrame FMU's parameters: the adapter registers these, the scene checks its keys and
# types against them, and StructureConfig.from_parameters reads them. Ranges live above.
PARAMETERS = (
    Param(
        "structure_kind",
        "string",
        default_of(StructureConfig, "kind"),
        "'frame' (lumped floors) or 'column' (N axial elements)",
    ),
    Param(
        "youngs_modulus_pa",
        "real",
        default_of(Section, "youngs_modulus_pa"),
        "Young's modulus of the columns [Pa]",
    ),
    Param(
        "poisson",
        "real",
        default_of(Section, "poisson"),
        "Poisson's ratio of concrete (eq 8) [-], 0 <= poisson < 0.5",
    ),
    Param("section_width_m", "real", default_of(Section, "width_m"), "column section width [m]"),
    Param(
        "section_depth_m",
        "real",
        default_of(Section, "depth_m"),
        "column section depth h, the crack's h in eq 8 [m]",
    ),
    Param("column_length_m", "real", default_of(ColumnConfig, "length_m"), "column: length L [m]"),
    Param(
        "column_density_kg_m3",
        "real",
        default_of(ColumnConfig, "density_kg_m3"),
        "column: density, lumped mass rho A L / N per node [kg/m3]",
    ),
    Param(
        "column_elements",
        "integer",
        default_of(ColumnConfig, "n_elements"),
        "column: number of axial elements N [-]",
    ),
    Param("column_crack_depth_ratio", "real", 0.0, "column: crack depth ratio a/h, 0 = intact, < 1 [-]"),
    Param(
        "column_crack_element", "integer", 0, "column: element holding the crack, 0 = at the clamped base [-]"
    ),
    Param(
        "column_crack_height_m",
        "real",
        -1.0,
        "column: crack height along the column in bending, -1 = the lower end of column_crack_element [m]",
    ),
    Param(
        "column_top_mass_kg",
        "real",
        default_of(ColumnConfig, "top_mass_kg"),
        "column: extra mass lumped at the top [kg]",
    ),
    Param(
        "storey_heights_m",
        "reals",
        tuple(s.height_m for s in paper_storeys()),
        "frame: storey heights, blank-separated, bottom first [m]",
    ),
    Param(
        "floor_masses_kg",
        "reals",
        tuple(s.floor_mass_kg for s in paper_storeys()),
        "frame: lumped floor masses, blank-separated, bottom first [kg]",
    ),
    Param(
        "columns_per_storey",
        "integer",
        default_of(Storey, "n_columns"),
        "frame: columns per storey, acting in parallel [-]",
    ),
    Param(
        "storey_crack_depth_ratios",
        "reals",
        (0.0,),
        "frame: crack depth ratio a/h of each storey's columns, blank-separated or one for all [-]",
    ),
    Param(
        "storey_crack_positions",
        "reals",
        (default_of(Storey, "crack_position"),),
        "frame: where each storey's column cracks sit along the column in sway, 0 = base, 0.5 = "
        "mid-height, 1 = top; blank-separated or one for all [-]",
    ),
    Param(
        "crack_compliance_form",
        "string",
        default_of(StructureConfig, "crack_form"),
        "a crack's compliance in bending: 'ostachowicz' (Ostachowicz-Krawczuk 1991) or "
        "'dimarogonas' (17-24 % less compliant over a/d 0.05-0.6) [-]",
    ),
    Param(
        "damping_kind",
        "string",
        default_of(Damping, "kind"),
        "'modal' (ratio on two modes), 'rayleigh' (coefficients) or 'none'",
    ),
    Param(
        "damping_ratio", "real", default_of(Damping, "ratio"), "modal damping ratio zeta on modes i and j [-]"
    ),
    Param(
        "damping_mode_i",
        "integer",
        default_of(Damping, "mode_i"),
        "first mode (1-based) that gets damping_ratio [-]",
    ),
    Param(
        "damping_mode_j",
        "integer",
        default_of(Damping, "mode_j"),
        "second mode (1-based) that gets damping_ratio [-]",
    ),
    Param(
        "rayleigh_beta_mass_1_s",
        "real",
        default_of(Damping, "beta_mass_1_s"),
        "Rayleigh mass coefficient beta1 (damping_kind='rayleigh') [1/s]",
    ),
    Param(
        "rayleigh_beta_stiffness_s",
        "real",
        default_of(Damping, "beta_stiffness_s"),
        "Rayleigh stiffness coefficient beta2 (damping_kind='rayleigh') [s]",
    ),
    Param(
        "max_internal_step_s",
        "real",
        default_of(StructureConfig, "max_step_s"),
        "largest Newmark step inside a doStep, 0 = one step per doStep [s]",
    ),
)

# The CrackedFrame FMU's outputs. Output node j (1-based) of ``n_nodes`` is the chain DOF
# ceil(j n_dof / n_nodes) - 1 (:func:`node_dofs`), so the last node is always the top. The
# FMU has OUTPUT_NODES of them unless its build chose another count (its modelDescription
# says); the adapter registers them from these tables and the monolithic reference reads the
# same model attributes.
OUTPUT_NODES = 4
NODE_OUTPUTS = (  # (quantity, description, FrameModel array)
    ("displacement", "vertical displacement relative to the base [m]", "displacement_m"),
    ("velocity", "vertical velocity relative to the base [m/s]", "velocity_m_s"),
    ("acceleration", "absolute vertical acceleration [m/s2]", "acceleration_m_s2"),
)
BASE_REACTION = (
    "base_reaction_force",
    "dynamic vertical force of the base on the structure, sum m_i a_i (gravity excluded) [N]",
    "base_reaction_n",
)
# Sway (frame_fmu.sway), driven by base_acceleration_x; registered after the axial outputs so
# those keep their value references. A structure that does not sway reports 0.
NODE_OUTPUTS_X = (
    ("displacement_x", "horizontal (sway) displacement relative to the base [m]", "displacement_x_m"),
    ("velocity_x", "horizontal (sway) velocity relative to the base [m/s]", "velocity_x_m_s"),
    ("acceleration_x", "absolute horizontal (sway) acceleration [m/s2]", "acceleration_x_m_s2"),
)
BASE_SHEAR = (
    "base_shear_force",
    "dynamic horizontal force of the base on the structure, r^T M a_abs (the base shear) [N]",
    "base_shear_n",
)


def output_names(n_nodes: int = OUTPUT_NODES, sway: bool = True) -> tuple[str, ...]:
    """The FMU's output variables, in modelDescription order: nodeJ.<quantity>, the base force,
    then (``sway``) nodeJ.<quantity>_x and the base shear."""
    nodes = tuple(f"node{j}.{q}" for j in range(1, n_nodes + 1) for q, _, _ in NODE_OUTPUTS)
    names = nodes + (BASE_REACTION[0],)
    if sway:
        names += sway_output_names(n_nodes)
    return names


def sway_output_names(n_nodes: int = OUTPUT_NODES) -> tuple[str, ...]:
    """The FMU's sway outputs: nodeJ.<quantity>_x, then the base shear."""
    nodes = tuple(f"node{j}.{q}" for j in range(1, n_nodes + 1) for q, _, _ in NODE_OUTPUTS_X)
    return nodes + (BASE_SHEAR[0],)


def is_sway_output(name: str) -> bool:
    """Whether an output name (without a structure's label) is one of the sway outputs."""
    return name == BASE_SHEAR[0] or any(name.endswith("." + q) for q, _, _ in NODE_OUTPUTS_X)


def node_dofs(n_dof: int, n_nodes: int = OUTPUT_NODES) -> list[int]:
    """Chain DOF (0-based) of each output node; the last one is the top."""
    return [max(0, math.ceil((j + 1) * n_dof / n_nodes) - 1) for j in range(n_nodes)]
