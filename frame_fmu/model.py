"""FrameModel: the structure's physics behind one call, advance(t, h, a_base[, a_base_x]).

Two independent linear models of one structure (small displacements: no P-delta, the crack
neither closes nor grows): the axial chain driven by the vertical base component, and the sway
model (frame_fmu.sway) driven by the horizontal one. The sway model is stepped only once its
input has been non-zero: at rest under zero input it stays exactly at rest, so a vertical-only
run costs what it did.

The same object runs inside the FMU (slave.py) and in the master's monolithic
reference run, which is how co-simulation error is measured.
"""

import math
from dataclasses import dataclass

import numpy as np

from sandframe_common.errors import ConfigError, SimulationError, require_positive
from sandframe_common.motion import check_input_acceleration

from .config import StructureConfig
from .newmark import AverageAcceleration, MatrixAverageAcceleration
from .structure import (
    assemble_stiffness,
    build_chain,
    build_sway,
    modes,
    rayleigh_coefficients,
    sway_modes,
)


@dataclass(frozen=True)
class ModalData:
    """Natural frequencies [Hz] and mass-normalised mode shapes of the structure."""

    frequency_hz: np.ndarray
    shapes: np.ndarray


class FrameModel:
    """Linear axial and sway response of a column or frame on a moving base.

    Outputs after each :meth:`advance` (arrays of shape (n_dof,), DOF 0 lowest):
    ``displacement_m`` and ``velocity_m_s`` relative to the base,
    ``acceleration_m_s2`` absolute, and ``base_reaction_n``: the dynamic force
    the base exerts on the structure, sum_i m_i a_abs_i (gravity excluded). In sway, at the
    same nodes: ``displacement_x_m``, ``velocity_x_m_s`` (relative), ``acceleration_x_m_s2``
    (absolute) and ``base_shear_n`` (r^T M a_abs). ``sway_refusal`` says why a structure cannot
    sway (None when it can); its sway outputs then stay 0 and a horizontal input is refused.
    """

    def __init__(self, config: StructureConfig):
        self.config = config
        self.chain = build_chain(config)
        self.stiffness = assemble_stiffness(self.chain.element_stiffness_n_m)
        try:
            omega, shapes = modes(self.stiffness, self.chain.mass_kg)
        except (np.linalg.LinAlgError, ValueError) as err:
            raise ConfigError(
                f"the structure's eigenvalue problem failed ({err}); check that section, masses and "
                "stiffness are of realistic magnitude"
            ) from err
        self.modal = ModalData(omega / (2.0 * math.pi), shapes)
        self.beta_mass_1_s, self.beta_stiffness_s = rayleigh_coefficients(config.damping, omega)
        self.damping = (
            self.beta_mass_1_s * np.diag(self.chain.mass_kg) + self.beta_stiffness_s * self.stiffness
        )
        self.integrator = AverageAcceleration(self.chain.mass_kg, self.damping, self.stiffness)
        self.base_acceleration_m_s2 = 0.0
        self.time_s = 0.0
        self._build_sway(config)

    _SWAY_PARTS = ("sway", "sway_modal", "sway_damping", "sway_integrator", "_sway_m_r")

    def _build_sway(self, config: StructureConfig) -> None:
        self.sway_refusal = config.sway_refusal()
        self.sway_moving = False  # stepped yet: before that the sway state is exactly zero
        self.base_acceleration_x_m_s2 = 0.0
        self._sway_zero = np.zeros(self.chain.n_dof)

    def __getattr__(self, name: str):
        # The sway model is built on its first use: a model asked only for its axial modes (crack
        # identification builds hundreds) does not pay for a beam assembly and its eigenproblem.
        if name not in FrameModel._SWAY_PARTS or "config" not in self.__dict__:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        self._build_sway_parts()
        return self.__dict__[name]

    def _build_sway_parts(self) -> None:
        self.sway, self.sway_modal = None, ModalData(np.zeros(0), np.zeros((0, 0)))
        self.sway_damping = self.sway_integrator = self._sway_m_r = None
        if self.sway_refusal is not None:
            return
        sway = build_sway(self.config)
        omega, shapes = sway_modes(sway)
        bm, bk = rayleigh_coefficients(self.config.damping, omega)
        m = sway.mass if sway.mass.ndim == 2 else np.diag(sway.mass)
        self.sway_damping = bm * m + bk * sway.stiffness
        self.sway_integrator = MatrixAverageAcceleration(m, self.sway_damping, sway.stiffness, sway.influence)
        self._sway_m_r = m @ sway.influence
        self.sway, self.sway_modal = sway, ModalData(omega / (2.0 * math.pi), shapes)

    @property
    def n_dof(self) -> int:
        """Degrees of freedom of the chain (floors or column nodes)."""
        return self.chain.n_dof

    def reset(self) -> None:
        """Back to rest at t = 0."""
        for arr in (self.integrator.x, self.integrator.v, self.integrator.a):
            arr[:] = 0.0
        if self.sway is not None:
            for arr in (self.sway_integrator.x, self.sway_integrator.v, self.sway_integrator.a):
                arr[:] = 0.0
        self.base_acceleration_m_s2 = 0.0
        self.base_acceleration_x_m_s2 = 0.0
        self.sway_moving = False
        self.time_s = 0.0

    def substeps(self, h: float) -> int:
        """Newmark steps for a communication step ``h`` [s] (refused above MAX_SUBSTEPS)."""
        return self.config.substeps(h)

    def get_state(self) -> dict:
        """A copy of the Newmark state (x, v, a), the held input and the clock; the matrices
        and their factorisation follow from the config and the step size."""
        it = self.integrator
        state = {"x": it.x.copy(), "v": it.v.copy(), "a": it.a.copy(),
                 "base_acceleration_m_s2": self.base_acceleration_m_s2, "time_s": self.time_s}  # fmt: skip
        if self.sway is not None:
            sw = self.sway_integrator
            state.update(x_x=sw.x.copy(), v_x=sw.v.copy(), a_x=sw.a.copy(), sway_moving=self.sway_moving,
                         base_acceleration_x_m_s2=self.base_acceleration_x_m_s2)  # fmt: skip
        return state

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` (refused for another DOF count)."""
        it = self.integrator
        if np.shape(state["x"]) != it.x.shape:
            raise ConfigError(
                f"state of {np.size(state['x'])} DOFs is not allowed: this structure has {it.x.size}"
            )
        it.x[:], it.v[:], it.a[:] = state["x"], state["v"], state["a"]
        self.base_acceleration_m_s2 = float(state["base_acceleration_m_s2"])
        self.time_s = float(state["time_s"])
        if self.sway is not None:  # a state saved before the structure swayed has none: at rest
            sw = self.sway_integrator
            for key, arr in (("x_x", sw.x), ("v_x", sw.v), ("a_x", sw.a)):
                arr[:] = state.get(key, 0.0)
            self.sway_moving = bool(state.get("sway_moving", False))
            self.base_acceleration_x_m_s2 = float(state.get("base_acceleration_x_m_s2", 0.0))

    def advance(
        self, t: float, h: float, base_acceleration_m_s2: float, base_acceleration_x_m_s2: float = 0.0
    ) -> None:
        """Advance from ``t`` to ``t + h`` [s] under base accelerations [m/s2] held over the step:
        vertical (axial response) and horizontal (sway).

        Transactional: a refused input or a non-finite result leaves the state at ``t``."""
        require_positive("step size h", h)
        check_input_acceleration("base_acceleration", base_acceleration_m_s2, t)
        if base_acceleration_x_m_s2 != 0.0:  # (a vertical-only run pays nothing for the sway)
            check_input_acceleration("base_acceleration_x", base_acceleration_x_m_s2, t)
        sway = base_acceleration_x_m_s2 != 0.0 or self.sway_moving
        if sway and self.sway is None:
            raise ConfigError(
                f"base_acceleration_x = {base_acceleration_x_m_s2!r} m/s2 at t = {t:.6g} s is not allowed: "
                f"this structure cannot sway ({self.sway_refusal})"
            )
        n_sub = self.substeps(h)
        it = self.integrator
        saved = (it.x.copy(), it.v.copy(), it.a.copy())
        it.advance(base_acceleration_m_s2, h, n_sub)
        ok = np.isfinite(it.x).all() and np.isfinite(it.v).all() and np.isfinite(it.a).all()
        if sway:  # computed, and taken only once both directions are finite
            sway_state = self.sway_integrator.step(base_acceleration_x_m_s2, h, n_sub)
            ok = ok and math.isfinite(sway_state.sum())  # a NaN or inf anywhere makes the sum one
        if not ok:
            it.x[:], it.v[:], it.a[:] = saved
            raise SimulationError(
                f"the structure's response became non-finite at t = {t + h:.6g} s under base "
                f"accelerations of {base_acceleration_m_s2!r} (vertical) and {base_acceleration_x_m_s2!r} "
                "(horizontal) m/s2 (the step is undone)"
            )
        if sway:
            self.sway_integrator.commit(sway_state)
        self.base_acceleration_m_s2 = base_acceleration_m_s2
        self.base_acceleration_x_m_s2 = base_acceleration_x_m_s2
        self.sway_moving = sway
        self.time_s = t + h

    @property
    def displacement_m(self) -> np.ndarray:
        """Displacements relative to the base, per DOF [m]."""
        return self.integrator.x

    @property
    def velocity_m_s(self) -> np.ndarray:
        """Velocities relative to the base, per DOF [m/s]."""
        return self.integrator.v

    @property
    def acceleration_m_s2(self) -> np.ndarray:
        """Absolute accelerations, per DOF [m/s2]."""
        return self.integrator.a + self.base_acceleration_m_s2

    @property
    def base_reaction_n(self) -> float:
        """Dynamic base force sum m_i a_i, gravity excluded [N]."""
        return float(self.chain.mass_kg @ self.acceleration_m_s2)

    # -- sway ----------------------------------------------------------------------------------
    def _sway_nodes(self, arr: np.ndarray) -> np.ndarray:
        return arr[self.sway.node_dof] if self.sway_moving else self._sway_zero

    @property
    def displacement_x_m(self) -> np.ndarray:
        """Lateral displacements relative to the base, per DOF of the axial chain's nodes [m]."""
        return self._sway_nodes(self.sway_integrator.x) if self.sway is not None else self._sway_zero

    @property
    def velocity_x_m_s(self) -> np.ndarray:
        """Lateral velocities relative to the base, per node [m/s]."""
        return self._sway_nodes(self.sway_integrator.v) if self.sway is not None else self._sway_zero

    @property
    def acceleration_x_m_s2(self) -> np.ndarray:
        """Absolute lateral accelerations, per node [m/s2]."""
        if self.sway is None:
            return self._sway_zero
        return self._sway_nodes(self.sway_integrator.a) + self.base_acceleration_x_m_s2

    @property
    def base_shear_n(self) -> float:
        """Dynamic base shear r^T M a_abs [N]: the horizontal force of the base on the structure."""
        if self.sway is None or not self.sway_moving:
            return 0.0
        sw = self.sway_integrator
        return float(self._sway_m_r @ (sw.a + sw.r * self.base_acceleration_x_m_s2))
