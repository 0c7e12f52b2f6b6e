"""FrameModel: the structure's physics behind one call, advance(t, h, base_acceleration).

The same object runs inside the FMU (slave.py) and in the master's monolithic
reference run, which is how co-simulation error is measured.
"""

import math
from dataclasses import dataclass

import numpy as np

from sandframe_common.errors import ConfigError, SimulationError, require_positive
from sandframe_common.motion import check_input_acceleration

from .config import StructureConfig
from .newmark import AverageAcceleration
from .structure import assemble_stiffness, build_chain, modes, rayleigh_coefficients


@dataclass(frozen=True)
class ModalData:
    """Natural frequencies [Hz] and mass-normalised mode shapes of the structure."""

    frequency_hz: np.ndarray
    shapes: np.ndarray


class FrameModel:
    """Linear axial response of a column or frame on a moving base.

    Outputs after each :meth:`advance` (arrays of shape (n_dof,), DOF 0 lowest):
    ``displacement_m`` and ``velocity_m_s`` relative to the base,
    ``acceleration_m_s2`` absolute, and ``base_reaction_n``: the dynamic force
    the base exerts on the structure, sum_i m_i a_abs_i (gravity excluded).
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

    @property
    def n_dof(self) -> int:
        """Degrees of freedom of the chain (floors or column nodes)."""
        return self.chain.n_dof

    def reset(self) -> None:
        """Back to rest at t = 0."""
        for arr in (self.integrator.x, self.integrator.v, self.integrator.a):
            arr[:] = 0.0
        self.base_acceleration_m_s2 = 0.0
        self.time_s = 0.0

    def substeps(self, h: float) -> int:
        """Newmark steps for a communication step ``h`` [s] (refused above MAX_SUBSTEPS)."""
        return self.config.substeps(h)

    def get_state(self) -> dict:
        """A copy of the Newmark state (x, v, a), the held input and the clock; the matrices
        and their factorisation follow from the config and the step size."""
        it = self.integrator
        return {"x": it.x.copy(), "v": it.v.copy(), "a": it.a.copy(),
                "base_acceleration_m_s2": self.base_acceleration_m_s2, "time_s": self.time_s}  # fmt: skip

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

    def advance(self, t: float, h: float, base_acceleration_m_s2: float) -> None:
        """Advance from ``t`` to ``t + h`` [s] under a base acceleration [m/s2] held over the step.

        Transactional: a refused input or a non-finite result leaves the state at ``t``."""
        require_positive("step size h", h)
        check_input_acceleration("base_acceleration", base_acceleration_m_s2, t)
        n_sub = self.substeps(h)
        it = self.integrator
        saved = (it.x.copy(), it.v.copy(), it.a.copy())
        it.advance(base_acceleration_m_s2, h, n_sub)
        if not (np.isfinite(it.x).all() and np.isfinite(it.v).all() and np.isfinite(it.a).all()):
            it.x[:], it.v[:], it.a[:] = saved
            raise SimulationError(
                f"the structure's response became non-finite at t = {t + h:.6g} s under a base "
                f"acceleration of {base_acceleration_m_s2!r} m/s2 (the step is undone)"
            )
        self.base_acceleration_m_s2 = base_acceleration_m_s2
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
