"""Axial spring-mass chains (the cracked column and the lumped-mass frame) and their sway models.

Both structures are chains clamped to a moving base: degree of freedom i is
joined to i-1 (or to the base for i = 0) by a spring of stiffness k_i. The
global stiffness is assembled from these element stiffnesses (k for intact,
k^D of eq 10 for cracked ones). The paper's printed matrices (13)-(14) are not
used: their free rows do not sum to zero (see docs/model.md).
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from sandframe_common.errors import ConfigError

from .config import ColumnConfig, Damping, FrameConfig, StructureConfig
from .crack import crack_spring_stiffness, series_stiffness
from .sway import (
    SwayMatrices,
    cantilever_matrices,
    chain_matrices,
    condensed_storey_stiffness,
    rotational_crack_compliance,
)


@dataclass(frozen=True)
class Chain:
    """A base-clamped chain.

    Attributes
    ----------
    element_stiffness_n_m : (n,) spring between DOF i-1 (base for i = 0) and DOF i [N/m]
    mass_kg : (n,) lumped mass of each DOF [kg]
    height_m : (n,) height of each DOF above the base [m]
    label : 'node' for a column, 'floor' for a frame
    """

    element_stiffness_n_m: np.ndarray
    mass_kg: np.ndarray
    height_m: np.ndarray
    label: str

    @property
    def n_dof(self) -> int:
        """Degrees of freedom of the chain."""
        return self.mass_kg.size


def assemble_stiffness(element_stiffness_n_m: np.ndarray, clamped: bool = True) -> np.ndarray:
    """Global stiffness matrix of a chain from its element stiffnesses.

    With ``clamped=False`` the base node is kept as DOF 0 (shape (n+1, n+1)),
    which is the unsupported assembly: a rigid translation gives zero force.
    """
    k = np.asarray(element_stiffness_n_m, dtype=float)
    n = k.size
    full = np.zeros((n + 1, n + 1))
    for e in range(n):
        full[e : e + 2, e : e + 2] += k[e] * np.array([[1.0, -1.0], [-1.0, 1.0]])
    return full[1:, 1:].copy() if clamped else full


def column_chain(cfg: ColumnConfig) -> Chain:
    """N axial elements of length L/N, k = N E A / L, masses m/N (eq 15)."""
    sec = cfg.section
    n = cfg.n_elements
    k_elem = n * sec.youngs_modulus_pa * sec.area_m2 / cfg.length_m
    k = np.full(n, k_elem)
    # Several cracks in one element add their compliances.
    compliance = np.full(n, 1.0 / k_elem)
    for crack in cfg.cracks:
        e = cfg.crack_element_index(crack)
        kx = crack_spring_stiffness(
            sec.youngs_modulus_pa, sec.area_m2, sec.depth_m, sec.poisson, crack.depth_ratio
        )
        compliance[e] += 1.0 / kx
    k = 1.0 / compliance
    mass = np.full(n, cfg.density_kg_m3 * sec.area_m2 * cfg.length_m / n)
    mass[-1] += cfg.top_mass_kg
    height = cfg.length_m * np.arange(1, n + 1) / n
    return Chain(k, mass, height, "node")


def storey_stiffness(storey) -> float:
    """Axial stiffness of one storey [N/m]: n_columns columns, each in series with its crack."""
    sec = storey.section
    k_col = sec.youngs_modulus_pa * sec.area_m2 / storey.height_m
    kx = crack_spring_stiffness(
        sec.youngs_modulus_pa, sec.area_m2, sec.depth_m, sec.poisson, storey.crack_depth_ratio
    )
    return storey.n_columns * series_stiffness(k_col, kx)


def frame_chain(cfg: FrameConfig) -> Chain:
    """The chain of a lumped-mass frame: storey stiffnesses (cracked in series), floor masses, heights."""
    k = np.array([storey_stiffness(s) for s in cfg.storeys])
    mass = np.array([s.floor_mass_kg for s in cfg.storeys])
    height = np.cumsum([s.height_m for s in cfg.storeys])
    return Chain(k, mass, height, "floor")


def build_chain(cfg: StructureConfig) -> Chain:
    """The chain of a column or a frame, as the config says."""
    return column_chain(cfg.column) if cfg.kind == "column" else frame_chain(cfg.frame)


def modes(stiffness: np.ndarray, mass_kg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Natural circular frequencies [rad/s] (ascending) and mass-normalised mode shapes (columns)."""
    eigval, shapes = scipy.linalg.eigh(stiffness, np.diag(mass_kg))
    return np.sqrt(np.clip(eigval, 0.0, None)), shapes


def rayleigh_coefficients(damping: Damping, omega_rad_s: np.ndarray) -> tuple[float, float]:
    """(beta_mass [1/s], beta_stiffness [s]) of C = beta_mass M + beta_stiffness K.

    For ``kind='modal'`` the ratio zeta is met exactly on modes i and j:
    zeta = beta_mass / (2 w) + beta_stiffness w / 2 at w = w_i, w_j. A structure
    with a single mode splits zeta equally between the two terms on that mode.
    """
    if damping.kind == "none":
        return 0.0, 0.0
    if damping.kind == "rayleigh":
        return float(damping.beta_mass_1_s), float(damping.beta_stiffness_s)
    n = omega_rad_s.size
    zeta = damping.ratio
    if n == 1:
        w = omega_rad_s[0]
        return zeta * w, zeta / w
    for name, mode in (("damping.mode_i", damping.mode_i), ("damping.mode_j", damping.mode_j)):
        if mode > n:
            raise ConfigError(f"{name} = {mode} is not allowed: expected 1 <= mode <= {n} (number of DOFs)")
    if damping.mode_i == damping.mode_j:
        raise ConfigError(
            f"damping.mode_j = {damping.mode_j} is not allowed: expected a mode other than mode_i"
        )
    wi, wj = omega_rad_s[damping.mode_i - 1], omega_rad_s[damping.mode_j - 1]
    beta_mass = 2.0 * zeta * wi * wj / (wi + wj)
    beta_stiffness = 2.0 * zeta / (wi + wj)
    return beta_mass, beta_stiffness


def storey_sway_stiffness(storey, crack_form: str = "ostachowicz") -> float:
    """Sway stiffness of one storey [N/m]: n_columns fixed-fixed columns under a rigid floor,
    12 E I / L^3 each intact, each reduced by its crack (a rotational spring at its position)."""
    sec = storey.section
    ei = sec.youngs_modulus_pa * sec.second_moment_m4
    cracks = []
    if storey.crack_depth_ratio > 0.0:
        c = rotational_crack_compliance(
            sec.youngs_modulus_pa, sec.second_moment_m4, sec.depth_m, sec.poisson,
            storey.crack_depth_ratio, crack_form,
        )  # fmt: skip
        cracks.append((storey.crack_position, c))
    return storey.n_columns * condensed_storey_stiffness(ei, storey.height_m, cracks)


def build_sway(cfg: StructureConfig) -> SwayMatrices:
    """The lateral model of a column (cracked cantilever in bending) or a frame (shear frame).
    Refused (ConfigError) where a crack is deeper than the bending compliance allows."""
    refusal = cfg.sway_refusal()
    if refusal is not None:
        raise ConfigError(refusal)
    if cfg.kind == "frame":
        storeys = cfg.frame.storeys
        k = [storey_sway_stiffness(s, cfg.crack_form) for s in storeys]
        return chain_matrices(k, [s.floor_mass_kg for s in storeys], np.cumsum([s.height_m for s in storeys]))
    col = cfg.column
    sec = col.section
    cracks = [
        (col.crack_height_m(c),
         rotational_crack_compliance(sec.youngs_modulus_pa, sec.second_moment_m4, sec.depth_m,
                                     sec.poisson, c.depth_ratio, cfg.crack_form))
        for c in col.cracks
    ]  # fmt: skip
    return cantilever_matrices(
        col.length_m,
        sec.youngs_modulus_pa * sec.second_moment_m4,
        col.density_kg_m3 * sec.area_m2,
        col.n_elements,
        cracks,
        col.top_mass_kg,
    )


def sway_modes(sway: SwayMatrices) -> tuple[np.ndarray, np.ndarray]:
    """Natural circular frequencies [rad/s] and mass-normalised shapes of the lateral model."""
    m = sway.mass if sway.mass.ndim == 2 else np.diag(sway.mass)
    eigval, shapes = scipy.linalg.eigh(sway.stiffness, m)
    return np.sqrt(np.clip(eigval, 0.0, None)), shapes
