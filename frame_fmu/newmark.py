"""Newmark constant average acceleration (gamma = 1/2, beta = 1/4), eqs (17)-(30).

Solves M x'' + C x' + K x = -M 1 a_base(t) in coordinates relative to the base.
Per step (eq 28, right as printed):

    [4M/dt^2 + 2C/dt + K] x1 = f1 + C (2/dt x0 + v0) + M (4/dt^2 x0 + 4/dt v0 + a0)
    v1 = 2/dt (x1 - x0) - v0            (eq 27, with the paper's x'' misprint read as x')
    a1 = M^-1 (f1 - C v1 - K x1)        (eq 30, M^-1 for the matrix case)

The base acceleration is piecewise constant over a communication step (the
soil reports the mean acceleration over each step). At a step boundary the
relative acceleration is re-evaluated from equilibrium with the new input, so
the load integral over the step is exact; the scheme is then the trapezoidal
rule on the first-order form: unconditionally stable, second order, and
energy conserving for an undamped linear system.
"""

import numpy as np
import scipy.linalg


class AverageAcceleration:
    """Integrator state and the factorised effective stiffness for one step size.

    Parameters
    ----------
    mass_kg : (n,) lumped masses
    damping : (n, n) viscous damping matrix [N s/m]
    stiffness : (n, n) stiffness matrix [N/m]
    """

    def __init__(self, mass_kg: np.ndarray, damping: np.ndarray, stiffness: np.ndarray):
        self.m = np.asarray(mass_kg, dtype=float)
        self.c = np.asarray(damping, dtype=float)
        self.k = np.asarray(stiffness, dtype=float)
        n = self.m.size
        self.x = np.zeros(n)
        self.v = np.zeros(n)
        self.a = np.zeros(n)
        self._dt = None
        self._keff_inv = None
        self._rhs = np.empty(n)
        self._tmp = np.empty(n)

    def _factorise(self, dt: float) -> None:
        # Factorised once per step size. The effective stiffness is symmetric positive
        # definite and tiny (n <= a few hundred), so its explicit inverse turns each
        # step into one matrix-vector product instead of a Python-level solve call.
        keff = self.k + (2.0 / dt) * self.c + np.diag(4.0 / dt**2 * self.m)
        factor = scipy.linalg.cho_factor(keff)
        self._keff_inv = scipy.linalg.cho_solve(factor, np.eye(self.m.size))
        self._dt = dt

    def equilibrium_acceleration(self, base_acceleration: float) -> np.ndarray:
        """Relative acceleration from equilibrium at the current x, v and input (eq 30)."""
        return -base_acceleration - (self.c @ self.v + self.k @ self.x) / self.m

    def advance(self, base_acceleration: float, h: float, n_sub: int) -> None:
        """Advance by ``h`` in ``n_sub`` equal steps under a constant base acceleration [m/s2]."""
        dt = h / n_sub
        if self._dt is None or dt != self._dt:
            self._factorise(dt)
        f = -self.m * base_acceleration
        x, v, a, rhs, tmp = self.x, self.v, self.a, self._rhs, self._tmp
        a[:] = self.equilibrium_acceleration(base_acceleration)
        c2, m4, m4v = 2.0 / dt, 4.0 / dt**2, 4.0 / dt
        for _ in range(n_sub):
            np.multiply(x, c2, out=tmp)
            tmp += v
            rhs[:] = f + self.c @ tmp + self.m * (m4 * x + m4v * v + a)
            x_new = self._keff_inv @ rhs
            v[:] = c2 * (x_new - x) - v
            x[:] = x_new
            a[:] = (f - self.c @ v - self.k @ x) / self.m

    def energy(self) -> float:
        """Kinetic (relative) plus strain energy [J]."""
        return 0.5 * float(self.m @ self.v**2) + 0.5 * float(self.x @ self.k @ self.x)


class MatrixAverageAcceleration:
    """The same scheme for a consistent (full) mass matrix and an influence vector.

    Solves M x'' + C x' + K x = -M r a_base(t), with r the DOFs a rigid base translation moves
    (1 on lateral translations, 0 on rotations). The sway models use it; the axial chain keeps
    :class:`AverageAcceleration` (lumped mass, r = 1), whose arithmetic it leaves unchanged.

    A communication step's ``n_sub`` Newmark steps under a held input are a linear map of the
    state at its start: (x, v) and the input give (x, v, a) at its end (a is re-evaluated from
    equilibrium at the step's start, so it carries no state of its own). The map is built once
    per step size by running the scheme on each unit state and on a unit input, and a step is
    then one matrix-vector product (:meth:`step`), the same numbers to round-off.

    Parameters
    ----------
    mass : (n,) lumped or (n, n) mass matrix
    damping, stiffness : (n, n)
    influence : (n,) influence vector r
    """

    def __init__(self, mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray, influence: np.ndarray):
        m = np.asarray(mass, dtype=float)
        self.m = np.diag(m) if m.ndim == 1 else m
        self.c = np.asarray(damping, dtype=float)
        self.k = np.asarray(stiffness, dtype=float)
        self.r = np.asarray(influence, dtype=float)
        n = self.r.size
        self.mr = self.m @ self.r  # load per unit base acceleration (with the minus sign below)
        self.m_inv = scipy.linalg.cho_solve(scipy.linalg.cho_factor(self.m), np.eye(n))
        # x, v, the held input and a as views of one array: a step is one product of the map with
        # its head (x, v, input), and taking it one copy (the map's input row is zero)
        self._state = np.zeros(3 * n + 1)
        self.x, self.v, self.a = self._state[:n], self._state[n : 2 * n], self._state[2 * n + 1 :]
        self._head = self._state[: 2 * n + 1]
        self._map_key = None
        self._map = None

    def equilibrium_acceleration(self, base_acceleration: float) -> np.ndarray:
        """Relative acceleration from equilibrium at the current x, v and input."""
        return self.m_inv @ (-self.mr * base_acceleration - self.c @ self.v - self.k @ self.x)

    def _newmark(self, x0: np.ndarray, v0: np.ndarray, base_acceleration: float, dt: float, n_sub: int,
                 keff_inv: np.ndarray) -> np.ndarray:  # fmt: skip
        """The scheme itself, step by step, from (x0, v0): (x, v, a) stacked after ``n_sub`` steps."""
        f = -self.mr * base_acceleration
        x, v = x0.copy(), v0.copy()
        a = self.m_inv @ (f - self.c @ v - self.k @ x)
        c2, m4, m4v = 2.0 / dt, 4.0 / dt**2, 4.0 / dt
        for _ in range(n_sub):
            rhs = f + self.c @ (c2 * x + v) + self.m @ (m4 * x + m4v * v + a)
            x_new = keff_inv @ rhs
            v = c2 * (x_new - x) - v
            x = x_new
            a = self.m_inv @ (f - self.c @ v - self.k @ x)
        return np.concatenate([x, v, a])

    def _build_map(self, h: float, n_sub: int) -> None:
        n, dt = self.r.size, h / n_sub
        keff = self.k + (2.0 / dt) * self.c + (4.0 / dt**2) * self.m
        keff_inv = scipy.linalg.cho_solve(scipy.linalg.cho_factor(keff), np.eye(n))
        unit = np.eye(2 * n + 1)  # each state on its own, then the input on its own
        columns = [self._newmark(e[:n], e[n : 2 * n], e[2 * n], dt, n_sub, keff_inv) for e in unit]
        self._map = np.insert(np.column_stack(columns), 2 * n, 0.0, axis=0)  # (3n + 1, 2n + 1)
        self._map_key = (h, n_sub)

    def step(self, base_acceleration: float, h: float, n_sub: int) -> np.ndarray:
        """The state ``h`` later in ``n_sub`` equal steps under a constant base acceleration
        [m/s2], without taking it: :meth:`commit` does (so a refused step costs no copy of the
        state). An opaque array: read x, v and a after the commit."""
        if self._map_key != (h, n_sub):
            self._build_map(h, n_sub)
        self._head[-1] = base_acceleration
        return self._map @ self._head

    def commit(self, state: np.ndarray) -> None:
        """Take a state from :meth:`step`."""
        self._state[:] = state

    def advance(self, base_acceleration: float, h: float, n_sub: int) -> None:
        """Advance by ``h`` in ``n_sub`` equal steps under a constant base acceleration [m/s2]."""
        self.commit(self.step(base_acceleration, h, n_sub))

    def energy(self) -> float:
        """Kinetic (relative) plus strain energy [J]."""
        return 0.5 * float(self.v @ self.m @ self.v) + 0.5 * float(self.x @ self.k @ self.x)
