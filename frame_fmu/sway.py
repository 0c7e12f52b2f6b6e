"""Sway: the structure in bending, with each crack a zero-length rotational spring.

Under horizontal base motion a column bends. An open edge crack of depth ``a`` in a
rectangular section of depth ``d`` (the depth in the sway direction) and second moment
I = b d^3 / 12 acts as a rotational spring of compliance c = 1 / k_r [rad/(N m)]:

  Ostachowicz and Krawczuk (1991), single-edge open crack, from the bending stress
  intensity factor (Tada's F(s), valid to a/d = 0.6) through the energy release rate:

    c = 6 pi (1 - nu^2) d f(a/d) / (E I)
    f(r) = 0.6272 r^2 - 1.04533 r^3 + 4.5948 r^4 - 9.9736 r^5 + 20.2948 r^6
           - 33.0351 r^7 + 47.1063 r^8 - 40.7556 r^9 + 19.6 r^10

  Dimarogonas (Dimarogonas and Paipetis 1983; Chondros and Dimarogonas 1980):

    c = 5.346 d I(a/d) / (E I)
    I(r) = 1.8624 r^2 - 3.95 r^3 + 16.375 r^4 - 37.226 r^5 + 76.81 r^6 - 126.9 r^7
           + 172 r^8 - 143.97 r^9 + 66.56 r^10

  (17 % less compliance than Ostachowicz-Krawczuk with nu = 0 at a/d = 0.05, 24 % at 0.6.)
  Both are refused above a/d = 0.6, where the stress intensity factor behind them stops.

Two structures sway:

- the **shear frame**: rigid floors on fixed-fixed columns; a storey's stiffness is the sum of
  its columns' 12 E I / L^3, each column's reduced by its cracks. The reduction follows from
  Euler-Bernoulli beam elements with the cracks as rotational springs, condensed to the
  floor's translation (exact for point loads: the cubic shape functions are the beam's static
  solution). For one crack at xi L the closed form is
  k / k0 = (1 + rho) / (1 + 4 rho (1 - 3 xi + 3 xi^2)), rho = E I / (k_r L): no change at
  mid-height (the inflection point of sway), toward 1/4 for a deep crack at an end.
- the **cantilever** (the paper's example 1 column in bending): Euler-Bernoulli beam elements
  with two DOFs a node (lateral u, rotation theta) and consistent mass, clamped at the base,
  a crack a zero-length rotational spring between two rotations of one node. Tip static
  flexibility: L^3 / (3 E I) + c (L - x_c)^2.

Linear and small-displacement: sway and the axial response are independent (no P-delta, no
crack closing); the FrameModel runs both from the two base components.
"""

import math
from dataclasses import dataclass

import numpy as np

from sandframe_common.errors import ConfigError, require, require_positive

MAX_BENDING_DEPTH_RATIO = 0.6
COMPLIANCE_FORMS = ("ostachowicz", "dimarogonas")
# Coefficients for powers 2..10 of the crack depth ratio.
_OSTACHOWICZ = (0.6272, -1.04533, 4.5948, -9.9736, 20.2948, -33.0351, 47.1063, -40.7556, 19.6)
_DIMAROGONAS = (1.8624, -3.95, 16.375, -37.226, 76.81, -126.9, 172.0, -143.97, 66.56)


def check_bending_depth_ratio(name: str, depth_ratio: float) -> None:
    """Refuse a crack depth ratio outside the bending compliance's range 0 <= a/d <= 0.6."""
    require(
        name,
        depth_ratio,
        f"0 <= a/d <= {MAX_BENDING_DEPTH_RATIO} for a crack in bending (the compliance's stress "
        "intensity factor stops there; the axial spring of eq 8 takes a/h < 1)",
        0.0 <= float(depth_ratio) <= MAX_BENDING_DEPTH_RATIO + 1e-12,
    )


def check_form(name: str, form: str) -> None:
    """Refuse an unknown compliance form, naming the known ones."""
    require(name, form, " or ".join(repr(f) for f in COMPLIANCE_FORMS), form in COMPLIANCE_FORMS)


def bending_compliance_function(depth_ratio: float, form: str = "ostachowicz") -> float:
    """f(a/d) (Ostachowicz-Krawczuk) or I(a/d) (Dimarogonas), dimensionless."""
    check_form("crack_compliance_form", form)
    check_bending_depth_ratio("crack depth ratio", depth_ratio)
    coeffs = _OSTACHOWICZ if form == "ostachowicz" else _DIMAROGONAS
    r = float(depth_ratio)
    return sum(c * r ** (p + 2) for p, c in enumerate(coeffs))


def rotational_crack_compliance(
    youngs_modulus_pa: float,
    second_moment_m4: float,
    section_depth_m: float,
    poisson: float,
    depth_ratio: float,
    form: str = "ostachowicz",
) -> float:
    """Crack compliance c [rad/(N m)] in bending; 0 for an intact section (a/d = 0)."""
    require_positive("youngs_modulus_pa", youngs_modulus_pa)
    require_positive("second_moment_m4", second_moment_m4)
    require_positive("section_depth_m", section_depth_m)
    f = bending_compliance_function(depth_ratio, form)
    ei = youngs_modulus_pa * second_moment_m4
    if form == "ostachowicz":
        return 6.0 * math.pi * (1.0 - poisson**2) * section_depth_m * f / ei
    return 5.346 * section_depth_m * f / ei


def fixed_fixed_ratio(rho: float, xi: float) -> float:
    """Closed form k / k0 of a fixed-fixed column (rigid floor on top) with one rotational
    spring at xi L, rho = E I / (k_r L) (rho = 0: intact)."""
    return (1.0 + rho) / (1.0 + 4.0 * rho * (1.0 - 3.0 * xi + 3.0 * xi * xi))


# -- Euler-Bernoulli beam elements --------------------------------------------------------------
def beam_stiffness(ei: float, length: float) -> np.ndarray:
    """4 x 4 stiffness of a beam element, DOFs (u1, theta1, u2, theta2) [N/m, N, N m/rad]."""
    L = length
    return (ei / L**3) * np.array(
        [[12.0, 6 * L, -12.0, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
         [-12.0, -6 * L, 12.0, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]]
    )  # fmt: skip


def beam_mass(mass_per_length: float, length: float) -> np.ndarray:
    """4 x 4 consistent mass of a beam element (cubic Hermite shape functions) [kg, kg m, kg m2]."""
    L = length
    return (mass_per_length * L / 420.0) * np.array(
        [[156.0, 22 * L, 54.0, -13 * L], [22 * L, 4 * L * L, 13 * L, -3 * L * L],
         [54.0, 13 * L, 156.0, -22 * L], [-13 * L, -3 * L * L, -22 * L, 4 * L * L]]
    )  # fmt: skip


@dataclass(frozen=True)
class BeamAssembly:
    """A vertical beam of elements between nodes, a crack a rotational spring at a node.

    DOF layout: each node has u (lateral) and a rotation; a cracked node has two rotations,
    below and above the crack, joined by the spring k_r = 1 / c. Node 0 is at the base.

    Attributes
    ----------
    heights_m : (n_nodes,) node heights [m]
    u_dof : (n_nodes,) index of each node's lateral DOF
    theta_below, theta_above : (n_nodes,) the rotation DOF the element below / above uses
    stiffness, mass : (n_dof, n_dof) unconstrained matrices
    """

    heights_m: np.ndarray
    u_dof: np.ndarray
    theta_below: np.ndarray
    theta_above: np.ndarray
    stiffness: np.ndarray
    mass: np.ndarray


def assemble_beam(
    heights_m, ei: float, mass_per_length: float, cracks: dict[int, float] | None = None
) -> BeamAssembly:
    """Assemble a beam over the node heights; ``cracks``: node index -> compliance c [rad/(N m)]."""
    h = np.asarray(heights_m, dtype=float)
    cracks = {i: c for i, c in (cracks or {}).items() if c > 0.0}
    n = h.size
    u_dof, below, above = np.zeros(n, int), np.zeros(n, int), np.zeros(n, int)
    d = 0
    for i in range(n):
        u_dof[i], below[i] = d, d + 1
        d += 2
        if i in cracks:
            above[i] = d
            d += 1
        else:
            above[i] = below[i]
    k, m = np.zeros((d, d)), np.zeros((d, d))
    for e in range(n - 1):
        idx = [u_dof[e], above[e], u_dof[e + 1], below[e + 1]]
        length = h[e + 1] - h[e]
        k[np.ix_(idx, idx)] += beam_stiffness(ei, length)
        m[np.ix_(idx, idx)] += beam_mass(mass_per_length, length)
    for i, c in cracks.items():
        kr = 1.0 / c
        pair = [below[i], above[i]]
        k[np.ix_(pair, pair)] += kr * np.array([[1.0, -1.0], [-1.0, 1.0]])
    return BeamAssembly(h, u_dof, below, above, k, m)


def _nodes_with(length_m: float, n_elements: int, crack_heights) -> tuple[np.ndarray, list[int]]:
    """Uniform nodes plus one at each crack height (merged within 1e-9 L); crack node indices."""
    grid = list(length_m * np.arange(n_elements + 1) / n_elements)
    for hc in crack_heights:
        if min(abs(hc - g) for g in grid) > 1e-9 * length_m:
            grid.append(float(hc))
    grid = np.array(sorted(grid))
    at = [int(np.argmin(np.abs(grid - hc))) for hc in crack_heights]
    return grid, at


def condensed_storey_stiffness(ei: float, length_m: float, cracks: list[tuple[float, float]] = ()) -> float:
    """Sway stiffness [N/m] of one fixed-fixed column under a rigid floor: the top's lateral
    force per unit top displacement, base clamped, top rotation held. ``cracks``: (xi, c) with
    xi the position along the column (0 = base, 1 = top) and c the compliance [rad/(N m)]."""
    heights, at = _nodes_with(length_m, 1, [xi * length_m for xi, _ in cracks])
    comp: dict[int, float] = {}
    for i, (_, c) in zip(at, cracks, strict=True):
        comp[i] = comp.get(i, 0.0) + c
    asm = assemble_beam(heights, ei, 0.0, comp)
    top = len(heights) - 1
    fixed = {asm.u_dof[0], asm.theta_below[0], asm.theta_above[top]}
    t = asm.u_dof[top]
    free = [j for j in range(asm.stiffness.shape[0]) if j not in fixed and j != t]
    k = asm.stiffness
    if not free:
        return float(k[t, t])
    kff = k[np.ix_(free, free)]
    kft = k[np.ix_(free, [t])]
    return float(k[t, t] - (kft.T @ np.linalg.solve(kff, kft))[0, 0])


@dataclass(frozen=True)
class SwayMatrices:
    """The lateral model as the integrator takes it.

    mass : (n,) lumped or (n, n) consistent [kg, ...]
    stiffness : (n, n) [N/m, ...]
    influence : (n,) 1 on the lateral translations, 0 on rotations (the base's rigid motion)
    node_dof : (n_nodes,) the lateral DOF at each node the axial model also has (its heights)
    heights_m : (n_nodes,) those nodes' heights [m]
    """

    mass: np.ndarray
    stiffness: np.ndarray
    influence: np.ndarray
    node_dof: np.ndarray
    heights_m: np.ndarray


def cantilever_matrices(
    length_m: float,
    ei: float,
    mass_per_length: float,
    n_elements: int,
    cracks: list[tuple[float, float]] = (),
    top_mass_kg: float = 0.0,
) -> SwayMatrices:
    """Clamped-free beam of ``n_elements`` equal elements (plus a node at each crack height);
    ``cracks``: (height [m], compliance [rad/(N m)]). The output nodes are the uniform ones above
    the base, L k / N for k = 1..N (the axial model's node heights)."""
    for hc, _ in cracks:
        if not 0.0 <= hc <= length_m:
            raise ConfigError(f"crack height {hc!r} m is not allowed: expected 0 <= height <= {length_m} m")
    heights, at = _nodes_with(length_m, n_elements, [hc for hc, _ in cracks])
    comp: dict[int, float] = {}
    for i, (_, c) in zip(at, cracks, strict=True):
        comp[i] = comp.get(i, 0.0) + c
    asm = assemble_beam(heights, ei, mass_per_length, comp)
    # A crack at the top of a free end carries no moment: its rotation above is free and massless.
    top = heights.size - 1
    fixed = {asm.u_dof[0], asm.theta_below[0]}
    if top in comp:
        fixed.add(asm.theta_above[top])
    keep = [j for j in range(asm.stiffness.shape[0]) if j not in fixed]
    pos = {j: p for p, j in enumerate(keep)}
    k = asm.stiffness[np.ix_(keep, keep)].copy()
    m = asm.mass[np.ix_(keep, keep)].copy()
    m[pos[asm.u_dof[top]], pos[asm.u_dof[top]]] += top_mass_kg
    influence = np.zeros(len(keep))
    for i in range(1, heights.size):
        influence[pos[asm.u_dof[i]]] = 1.0
    uniform = length_m * np.arange(1, n_elements + 1) / n_elements
    node_idx = [int(np.argmin(np.abs(heights - hu))) for hu in uniform]
    node_dof = np.array([pos[asm.u_dof[i]] for i in node_idx])
    return SwayMatrices(m, k, influence, node_dof, heights[node_idx])


def chain_matrices(storey_stiffness_n_m, floor_mass_kg, heights_m) -> SwayMatrices:
    """The shear frame: floors joined by storey sway stiffnesses, lumped floor masses."""
    ks = np.asarray(storey_stiffness_n_m, dtype=float)
    n = ks.size
    k = np.zeros((n, n))
    for i in range(n):  # storey i joins floor i - 1 (the base for i = 0) to floor i
        k[i, i] += ks[i]
        if i > 0:
            k[i - 1, i - 1] += ks[i]
            k[i - 1, i] -= ks[i]
            k[i, i - 1] -= ks[i]
    m = np.asarray(floor_mass_kg, dtype=float)
    n = m.size
    return SwayMatrices(m, k, np.ones(n), np.arange(n), np.asarray(heights_m, dtype=float))
