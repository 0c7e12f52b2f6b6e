"""GrainSystem: the grain arrays, the neighbour-list buffers and the stepping call.

Shared by deposit settling (packing.py) and the shaken run (model.py). One Python
call advances many steps inside the numba kernel; nothing here loops over grains.
"""

import math
import time

import numba
import numpy as np

from sandframe_common.errors import SimulationError
from sandframe_common.mechanics import springs_in_series

from . import kernels as K
from .threads import CHUNKED_MIN_GRAINS, FORCE_CHUNKS, ThreadChooser, cores_available, work_ns

# At most this much work in one kernel call (a few seconds of one core: `sandframe bench`
# measures its grain-steps per second): the longest a second Ctrl-C waits for Python. Settling
# calls the kernel in chunks of the same size.
KERNEL_CALL_GRAIN_STEPS = 5e7


class SoilInstabilityError(SimulationError):
    """The DEM integration went unstable (overlap too large or a non-finite force)."""


def restitution_to_beta(e: float) -> float:
    """Damping ratio of the contact dashpot from the restitution coefficient (eq 4 / (2 sqrt(k m)))."""
    le = math.log(e)
    return -le / math.sqrt(math.pi**2 + le**2)


def pair_tables(layers, friction_override: float | None = None):
    """(kn, ks, beta, mu, mu_roll) tables (n_mat + 1)^2; the last index is the rigid base.

    Mixing rule between layers a and b: springs in series for k (2 ka kb / (ka + kb), = ka
    when equal), mean damping ratio, smaller friction. Against the base a grain uses its own.
    """
    n = len(layers)
    kn = np.zeros((n + 1, n + 1))
    ks = np.zeros_like(kn)
    beta = np.zeros_like(kn)
    mu = np.zeros_like(kn)
    mur = np.zeros_like(kn)
    props = [
        (
            L.k_n,
            L.k_s,
            restitution_to_beta(L.restitution),
            L.friction if friction_override is None else friction_override,
            L.rolling_friction,
        )
        for L in layers
    ]
    props.append(None)
    for a in range(n + 1):
        for b in range(n + 1):
            pa, pb = props[a], props[b]
            if pa is None and pb is None:
                continue
            pa = pa or pb
            pb = pb or pa
            # Each grain's half of the contact is a spring 2 k: in series they give k for equals.
            kn[a, b] = 2.0 * springs_in_series(pa[0], pb[0])
            ks[a, b] = 2.0 * springs_in_series(pa[1], pb[1])
            beta[a, b] = 0.5 * (pa[2] + pb[2])
            mu[a, b] = min(pa[3], pb[3])
            mur[a, b] = min(pa[4], pb[4])
    return kn, ks, beta, mu, mur


class GrainSystem:
    """Grains, contact tables and neighbour lists for one deposit.

    Parameters
    ----------
    pos : (n, 2) positions [m]; radius, mass, inertia : (n,); mat : (n,) int layer index
    tables : (kn, ks, beta, mu, mu_roll) from :func:`pair_tables`
    width_m : period in x; gravity_m_s2 ; skin_m : Verlet skin
    """

    def __init__(
        self,
        pos,
        radius,
        mass,
        inertia,
        mat,
        tables,
        width_m,
        gravity_m_s2,
        skin_m,
        tangential: bool,
        rolling: bool,
    ):
        n = radius.size
        self.pos = np.ascontiguousarray(pos, dtype=float)
        self.vel = np.zeros((n, 2))
        self.omega = np.zeros(n)
        self.force = np.zeros((n, 2))
        self.torque = np.zeros(n)
        self.radius = np.ascontiguousarray(radius, dtype=float)
        self.mass = np.ascontiguousarray(mass, dtype=float)
        self.inertia = np.ascontiguousarray(inertia, dtype=float)
        self.mat = np.ascontiguousarray(mat, dtype=np.int64)
        self.set_tables(tables)
        self.width = float(width_m)
        self.gravity = float(gravity_m_s2)
        self.skin = float(skin_m)
        self.tangential = bool(tangential)
        self.rolling = bool(rolling)
        self.base = np.zeros(3)  # y [m], v [m/s], a [m/s2]
        # The base's motion simulated in its own frame (a pseudo-force; kernels.run_steps' frame):
        # x (horizontal, always so) and y (a rough base's vertical); their (x, v, a) and the
        # frame's acceleration (ax, ay) in the forces now.
        self.base_x = np.zeros(3)
        self.base_fy = np.zeros(3)
        self.frame_applied = np.zeros(2)
        self.fixed = np.zeros(0, np.int64)  # grains fixed to the base (a rough base)
        self.frame_motion = ((K.MOTION_CONSTANT_ACCELERATION, 0.0, 0.0, 0.0),) * 2
        self.frame_active = 0
        self.wall_hist = np.zeros((n, 2))
        self.wall_cn = np.zeros(n)
        self.ref_pos = self.pos.copy()
        self.current = np.zeros(1, np.int64)
        self.status = np.zeros(2, np.int64)
        self.stats = np.zeros(K.N_STATS)
        self.capacity = 0
        self._energy = None
        self._pe_start = 0.0
        self.set_threads(1, chunks=1)
        self._allocate(max(16, 4 * n))
        self.rebuild()

    def set_threads(self, threads: int, chunks: int | None = None) -> None:
        """Force-pass threads: 0 = automatic (one or two, whichever is faster now:
        soil_fmu.threads), 1 = this thread, k > 1 = k threads. The grains are summed in
        ``chunks`` chunks (default: FORCE_CHUNKS for threads 0-2, else k; below
        CHUNKED_MIN_GRAINS one chunk for threads 0 and 1), so threads 0, 1 and 2 give the same
        bits (0 and 1 below CHUNKED_MIN_GRAINS); ``chunks = 1`` is the plain serial pass.
        Settling fixes the chunk count by the deposit's size alone (soil_fmu.packing.settle)."""
        k = max(0, int(threads))
        n = self.radius.size
        if chunks is None:
            if k <= 1 and n < CHUNKED_MIN_GRAINS:
                chunks = 1  # a small deposit: threads never pay, the plain pass is the fastest
            else:
                chunks = FORCE_CHUNKS if k <= FORCE_CHUNKS else k
        chunks = max(1, int(chunks))
        self.threads = k
        self.chunks = chunks
        self._acc = np.zeros((max(chunks, 1), n, K.ACC_COLUMNS))  # chunk k's force sums
        self._packed = np.zeros((n, K.PACK_COLUMNS))
        self._cstats = np.zeros((chunks, K.N_FORCE_STATS))
        # chunks > 1: 1 = the threads run the chunks, 0 = this thread runs them one after another
        self._threaded = np.array([1 if k > 1 and chunks > 1 else 0], np.int64)
        self._scratch = (self._acc, self._packed, self._cstats, np.zeros(K.N_FORCE_STATS), self._threaded)
        can = chunks > 1 and cores_available() >= 2 and numba.config.NUMBA_NUM_THREADS >= 2
        self.chooser = ThreadChooser(can) if k == 0 and chunks > 1 else None

    # The kernels' argument bundles (soil_fmu.kernels.run_steps documents each tuple's order).
    def grains(self) -> tuple:
        """(pos, vel, omega, force, torque, radius, mass, inertia, mat): the grain arrays."""
        return (self.pos, self.vel, self.omega, self.force, self.torque, self.radius, self.mass, self.inertia,
                self.mat)  # fmt: skip

    def tables(self) -> tuple:
        """(kn, ks, beta, mu, mu_roll): the pair tables."""
        return (self.kn, self.ks, self.beta, self.mu, self.mur)

    def lists(self) -> tuple:
        """(starts, js, hists, coefs, current, ref_pos): both neighbour-list buffers."""
        return (self.nb_start, self.nb_j, self.nb_hist, self.nb_coef, self.current, self.ref_pos)

    def pairs(self) -> tuple:
        """(start, j, hist, coef) of the live neighbour list (coef: kernels.PAIR_* rows)."""
        c = int(self.current[0])
        return (self.nb_start[c], self.nb_j[c], self.nb_hist[c], self.nb_coef[c])

    def frame(self) -> tuple:
        """(motion_x, motion_y, base_x, base_fy, applied, fixed, active): kernels.run_steps' frame."""
        mx, my = self.frame_motion
        return (mx, my, self.base_x, self.base_fy, self.frame_applied, self.fixed, self.frame_active)

    def set_frame(self, motion_x=None, motion_y=None, fixed=None) -> None:
        """The base's motion in its own frame: ``motion_x`` / ``motion_y`` (kind, amp, omega_f,
        t_ramp) or None (at rest; a held acceleration goes in base_x / base_fy[2]), and the grains
        ``fixed`` to the base (their velocities and spins set to rest). With neither motion nor
        fixed grains the frame is off: the kernel runs as without one, bit for bit."""
        rest = (K.MOTION_CONSTANT_ACCELERATION, 0.0, 0.0, 0.0)
        self.frame_motion = (tuple(motion_x or rest), tuple(motion_y or rest))
        if fixed is not None:
            self.fixed = np.ascontiguousarray(fixed, dtype=np.int64)
            self.vel[self.fixed] = 0.0
            self.omega[self.fixed] = 0.0
        self.frame_active = int(motion_x is not None or motion_y is not None or self.fixed.size > 0)

    def wall(self) -> tuple:
        """(wall_hist, wall_cn): contact history and dashpots against the base."""
        return (self.wall_hist, self.wall_cn)

    def set_tables(self, tables):
        """Install new pair tables (kn, ks, beta, mu, mu_roll) and refresh the pairs' coefficients."""
        self.kn, self.ks, self.beta, self.mu, self.mur = (np.ascontiguousarray(t) for t in tables)
        if hasattr(self, "nb_coef"):
            self.refresh_coefficients()

    @property
    def n(self) -> int:
        """Number of grains."""
        return self.radius.size

    def _allocate(self, capacity: int) -> None:
        n = self.n
        self.capacity = int(capacity)
        self.nb_start = (np.zeros(n + 1, np.int64), np.zeros(n + 1, np.int64))
        self.nb_j = (np.zeros(capacity, np.int32), np.zeros(capacity, np.int32))  # half the bytes of int64
        self.nb_hist = (np.zeros((capacity, 2)), np.zeros((capacity, 2)))
        self.nb_coef = (np.zeros((capacity, K.PAIR_COLUMNS)), np.zeros((capacity, K.PAIR_COLUMNS)))

    def live(self):
        """(start, j, hist) of the live neighbour list."""
        c = int(self.current[0])
        return self.nb_start[c], self.nb_j[c], self.nb_hist[c]

    def refresh_coefficients(self) -> None:
        """Recompute the live list's pair coefficients and the per-grain dashpots on the base."""
        c = int(self.current[0])
        K.pair_coefficients(self.nb_start[c], self.nb_j[c], self.mass, self.mat, self.tables(),
                            self.nb_coef[c])  # fmt: skip
        K.wall_damping(self.mass, self.mat, self.kn, self.beta, self.wall_cn)

    def rebuild(self) -> None:
        """Rebuild the live list (keeping contact history), growing the buffers if needed."""
        cur = int(self.current[0])
        old = (self.nb_start[cur].copy(), self.nb_j[cur].copy(), self.nb_hist[cur].copy())
        while True:
            cnt = K.build_neighbours(
                self.pos,
                self.radius,
                self.width,
                self.skin,
                self.nb_start[cur],
                self.nb_j[cur],
                self.capacity,
            )
            if cnt >= 0:
                break
            self._allocate(int(-cnt * 1.5) + 16)
            cur = 0
            self.current[0] = 0
        K.transfer_history(
            self.n, old[0], old[1], old[2], self.nb_start[cur], self.nb_j[cur], self.nb_hist[cur]
        )
        self.ref_pos[:] = self.pos
        self.refresh_coefficients()
        self._energy = None

    def compute_forces(self, dt: float) -> np.ndarray:
        """Forces at the current state into self.force/torque; returns the force pass's
        statistics (N_FORCE_STATS,), read by the kernels' FORCE_* slot names."""
        fstats = np.zeros(K.N_FORCE_STATS)
        K.compute_forces(
            self.grains(), self.tables(), self.pairs(), self.wall(), self.gravity, self.width, self.base[0],
            self.base[1], dt, self.tangential, self.rolling, fstats, 1, self._packed, self._acc,
        )  # fmt: skip
        self._energy = self.kinetic_energy() + self.potential_energy() + float(fstats[K.FORCE_SPRINGS])
        return fstats

    def _kernel_call(self, kernel, *args) -> int:
        """One stepping kernel call (run_steps, fire_steps); returns the steps it did. With
        automatic threads the chooser picks the pass for the call and is told its time."""
        chooser = self.chooser
        if chooser is None:
            kernel(*args)
            return int(self.status[K.STATUS_STEPS])
        threaded = chooser.threaded()
        self._threaded[0] = 1 if threaded else 0
        t_call = time.perf_counter()
        kernel(*args)
        seconds = time.perf_counter() - t_call
        steps = int(self.status[K.STATUS_STEPS])
        if kernel is K.run_steps:
            contact_steps = float(self.stats[K.STAT_CONTACT_STEPS])
            rebuilds = int(self.stats[K.STAT_REBUILDS])
        else:  # FIRE: its last pass's contacts for every step, its rebuilds not counted
            contact_steps, rebuilds = steps * float(self._scratch[3][K.FORCE_CONTACTS]), 0
        pairs = int(self.live()[0][-1])
        chooser.record(threaded, seconds / max(work_ns(self.n, steps, pairs, contact_steps, rebuilds), 1.0))
        return steps

    def run(
        self,
        n_steps: int,
        t0: float,
        dt: float,
        motion_kind: int,
        amp: float = 0.0,
        omega_f: float = 0.0,
        local_damping: float = 0.0,
        max_overlap_ratio: float = 0.5,
        check_energy: bool = True,
        t_ramp: float = 0.0,
    ):
        """Advance ``n_steps`` steps of ``dt`` [s] from ``t0``; returns the step statistics
        (N_STATS,), read by the kernels' STAT_* slot names.

        Instability is detected two ways: an overlap above ``max_overlap_ratio`` (or a
        non-finite force) inside the kernel, and, with ``check_energy``, the energy balance
        over the call: dashpots and friction only dissipate, so the total energy may exceed
        its start value plus the work of the base by no more than the integrator's bounded
        error. An explicit step beyond the stability limit breaks that within a few steps.
        """
        done = 0
        work = 0.0
        frame_work = 0.0
        max_ratio = 0.0
        force_sum = 0.0  # base force x steps, over every kernel call of this run
        if self._energy is None:
            self.compute_forces(0.0)
        e_start = self._energy
        self._pe_start = self.potential_energy()
        # At most KERNEL_CALL_GRAIN_STEPS per kernel call: Python sees a second Ctrl-C between
        # calls (a long call held it for seconds). Below that, one call, as always (splitting a
        # call changes the round-off: two half kicks instead of one).
        chunk = max(1, int(KERNEL_CALL_GRAIN_STEPS // max(self.n, 1)))
        while done < n_steps:
            steps = self._kernel_call(
                K.run_steps,
                min(n_steps - done, chunk), t0 + done * dt, dt, self.grains(), self.tables(), self.lists(),
                self.wall(),
                (motion_kind, amp, omega_f, t_ramp), self.base, self.frame(),
                (self.gravity, self.width, self.skin, self.capacity, self.tangential, self.rolling,
                 local_damping, max_overlap_ratio),
                self.stats, self.status, self._scratch,
            )  # fmt: skip
            done += steps
            work += float(self.stats[K.STAT_BASE_WORK])
            frame_work += float(self.stats[K.STAT_FRAME_WORK])
            max_ratio = max(max_ratio, float(self.stats[K.STAT_MAX_OVERLAP]))
            force_sum += float(self.stats[K.STAT_BASE_FORCE]) * steps
            e = self.stats
            self._energy = float(e[K.STAT_KINETIC] + e[K.STAT_GRAVITY] + e[K.STAT_SPRINGS])
            code = int(self.status[K.STATUS_CODE])
            if code == K.STATUS_NEIGHBOUR_OVERFLOW:
                self._grow(int(self.stats[K.STAT_CONTACTS]))
                continue
            if code != K.STATUS_OK:
                t_fail = t0 + done * dt
                what = (
                    "a non-finite force"
                    if code == K.STATUS_NON_FINITE
                    else f"an overlap of {max_ratio:.3g} x the grain radius (limit {max_overlap_ratio})"
                )
                raise SoilInstabilityError(
                    f"DEM integration unstable at t = {t_fail:.6g} s (step {done} of this call, "
                    f"dt = {dt:.4g} s): {what}. Use a smaller numerics.dt_s or the automatic step."
                )
        if check_energy:
            excess = self._energy - e_start - work - frame_work
            scale = float(np.sum(self.mass)) * max(self.gravity, 1.0) * float(np.mean(self.radius))
            tol = 1e-3 * scale + 1e-2 * (abs(e_start - self._pe_start) + abs(work) + abs(frame_work))
            if excess > tol or not math.isfinite(excess):
                raise SoilInstabilityError(
                    f"DEM integration unstable between t = {t0:.6g} s and {t0 + n_steps * dt:.6g} s "
                    f"(dt = {dt:.4g} s): the energy grew by {excess:.3g} J more than the base put in "
                    f"(allowed {tol:.3g} J). Use a smaller numerics.dt_s or the automatic step."
                )
        self.stats[K.STAT_BASE_WORK] = work
        self.stats[K.STAT_FRAME_WORK] = frame_work
        # After a buffer overflow the kernel was called more than once: the step's statistics
        # cover all of its calls.
        self.stats[K.STAT_MAX_OVERLAP] = max_ratio
        self.stats[K.STAT_BASE_FORCE] = force_sum / max(done, 1)
        return self.stats

    def new_fire_state(self, dt: float) -> np.ndarray:
        """The state of a FIRE relaxation (kernels.FIRE_SLOTS) starting at step ``dt`` [s]."""
        fire = np.zeros(K.FIRE_SLOTS)
        fire[K.FIRE_DT] = dt
        fire[K.FIRE_ALPHA] = K.FIRE_ALPHA_START
        return fire

    def relax(self, n_steps: int, fire: np.ndarray, dt_max: float, dt_min: float,
              max_overlap_ratio: float = 0.5) -> None:  # fmt: skip
        """``n_steps`` FIRE steps (kernels.fire_steps) of a frictionless packing on the base at
        rest, ``fire`` (from :meth:`new_fire_state`) carried on; raises SoilInstabilityError on
        an overlap above ``max_overlap_ratio`` or a non-finite force."""
        if self.tangential:
            raise SimulationError("FIRE relaxation is for frictionless packings (no tangential springs)")
        done = 0
        while done < n_steps:
            done += self._kernel_call(
                K.fire_steps,
                n_steps - done, self.grains(), self.tables(), self.lists(), self.wall(), self.base[0],
                (self.gravity, self.width, self.skin, self.capacity, dt_max, dt_min, max_overlap_ratio),
                fire, self.status, self._scratch,
            )  # fmt: skip
            code = int(self.status[K.STATUS_CODE])
            if code == K.STATUS_NEIGHBOUR_OVERFLOW:
                self._grow(int(self._scratch[3][K.FORCE_CONTACTS]))
                continue
            if code != K.STATUS_OK:
                raise SoilInstabilityError(
                    f"FIRE relaxation unstable after {done} steps (step {fire[K.FIRE_DT]:.3g} s, at most "
                    f"{dt_max:.3g} s)"
                )
        self._energy = None

    # -- state (rollback of a refused step; FMU get/set state) -----------------------------------
    _STATE_ARRAYS = ("pos", "vel", "omega", "force", "torque", "base", "wall_hist", "ref_pos", "base_x",
                     "base_fy", "frame_applied")  # fmt: skip

    def new_state(self) -> dict:
        """Buffers for :meth:`save_state`, allocated once."""
        state = {k: np.empty_like(getattr(self, k)) for k in self._STATE_ARRAYS}
        state["_capacity"] = -1
        return state

    def save_state(self, state: dict) -> None:
        """Copy the full dynamic state (grains, base, live neighbour list with its contact
        history) into ``state`` without allocating, unless the list has grown since."""
        for k in self._STATE_ARRAYS:
            np.copyto(state[k], getattr(self, k))
        start, nbj, hist = self.live()
        if state["_capacity"] != self.capacity:
            state.update(nb_start=np.empty_like(start), nb_j=np.empty_like(nbj), nb_hist=np.empty_like(hist),
                         _capacity=self.capacity)  # fmt: skip
        m = int(start[-1])
        np.copyto(state["nb_start"], start)
        state["nb_j"][:m] = nbj[:m]
        state["nb_hist"][:m] = hist[:m]
        state["_energy"] = math.nan if self._energy is None else self._energy

    def restore_state(self, state: dict) -> None:
        """Back to a state saved by :meth:`save_state` (the list goes into buffer 0)."""
        for k in self._STATE_ARRAYS:
            if k in state:
                np.copyto(getattr(self, k), state[k])
            else:  # a state saved before the base moved in its own frame: the frame at rest
                getattr(self, k)[...] = 0.0
        m = int(state["nb_start"][-1])
        if m > self.capacity:
            self._allocate(int(m * 1.5) + 16)
        self.current[0] = 0
        self.nb_start[0][:] = state["nb_start"]
        self.nb_j[0][:m] = state["nb_j"][:m]
        self.nb_hist[0][:m] = state["nb_hist"][:m]
        # The pair coefficients are derived data, recomputed rather than carried: a state saved
        # by another version of the code (FMU state bytes) may have meant other columns.
        self.refresh_coefficients()
        energy = float(state["_energy"])
        self._energy = None if math.isnan(energy) else energy

    def _grow(self, needed: int) -> None:
        """Grow both neighbour buffers, keeping the live list and its history."""
        c = int(self.current[0])
        start, nbj, hist = self.live()
        m = int(start[-1])  # the live entries (the buffers may be longer)
        start, nbj, hist, coef = start.copy(), nbj[:m].copy(), hist[:m].copy(), self.nb_coef[c][:m].copy()
        self._allocate(max(int(needed * 1.5) + 16, m))
        self.current[0] = 0
        self.nb_start[0][:] = start
        self.nb_j[0][:m] = nbj
        self.nb_hist[0][:m] = hist
        self.nb_coef[0][:m] = coef

    # -- diagnostics -----------------------------------------------------------------------------
    def kinetic_energy(self) -> float:
        """Translational and rotational kinetic energy of the grains [J]."""
        return 0.5 * float(np.sum(self.mass[:, None] * self.vel**2) + np.sum(self.inertia * self.omega**2))

    def potential_energy(self) -> float:
        """Gravitational energy of the grains above y = 0 [J]."""
        return float(np.sum(self.mass * self.gravity * self.pos[:, 1]))

    def elastic_energy(self) -> float:
        """Energy in the contact springs [J] (forces are re-evaluated with dt = 0)."""
        force, torque = self.force.copy(), self.torque.copy()
        e = float(self.compute_forces(0.0)[K.FORCE_SPRINGS])
        self.force[:], self.torque[:] = force, torque
        return e

    def contact_pairs(self, with_mask: bool = False):
        """(i, j, n (m,2), overlap) of the grain-grain contacts now; for diagnostics, tests and
        soil_fmu.measure. ``with_mask``: also which live neighbour-list entries they are (to
        read their contact history)."""
        start, nbj, _ = self.live()
        counts = np.diff(start)
        i = np.repeat(np.arange(self.n), counts)
        j = nbj[: start[-1]]
        d = self.pos[j] - self.pos[i]
        d[:, 0] -= self.width * np.floor(d[:, 0] / self.width + 0.5)
        dist = np.hypot(d[:, 0], d[:, 1])
        overlap = self.radius[i] + self.radius[j] - dist
        m = overlap > 0.0
        out = (i[m], j[m], d[m] / dist[m, None], overlap[m])
        return (*out, m) if with_mask else out

    def stiffness_operator(self):
        """(K, m): the contact network's linearised stiffness over (x, y, theta) of every grain
        (scipy CSR, 3n x 3n) and the matching masses and inertias (3n,). Normal springs along
        n; with friction the tangential springs, coupled to the spins by the radii; grains within
        a skin of the base get its springs (a contact that comes and goes), as in the Gershgorin
        bound, which uses the same coefficients."""
        from scipy.sparse import coo_matrix

        n = self.n
        i, j, nvec, _ = self.contact_pairs()
        a, b = self.mat[i], self.mat[j]
        rows, cols, vals = [], [], []

        def add(k, dofs, coeff):
            q = dofs.shape[1]
            rows.append(np.repeat(dofs, q, axis=1).ravel())
            cols.append(np.tile(dofs, (1, q)).ravel())
            vals.append((k[:, None, None] * coeff[:, :, None] * coeff[:, None, :]).ravel())

        dofs = np.stack([3 * i, 3 * i + 1, 3 * j, 3 * j + 1], axis=1)
        add(self.kn[a, b], dofs, np.concatenate([-nvec, nvec], axis=1))
        wall = self.kn.shape[0] - 1
        near = np.flatnonzero(self.pos[:, 1] - self.radius - self.base[0] < self.skin)
        add(self.kn[self.mat[near], wall], (3 * near + 1)[:, None], np.ones((near.size, 1)))
        if self.tangential:
            t = np.stack([-nvec[:, 1], nvec[:, 0]], axis=1)
            dofs_t = np.concatenate([dofs, np.stack([3 * i + 2, 3 * j + 2], axis=1)], axis=1)
            coeff_t = np.concatenate([-t, t, -self.radius[i, None], -self.radius[j, None]], axis=1)
            add(self.ks[a, b], dofs_t, coeff_t)
            add(self.ks[self.mat[near], wall], np.stack([3 * near, 3 * near + 2], axis=1),
                np.stack([np.ones(near.size), self.radius[near]], axis=1))  # fmt: skip
        k = coo_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(3 * n, 3 * n)
        )
        m = np.stack([self.mass, self.mass, self.inertia], axis=1).ravel()
        return k.tocsr(), m

    def stability_limit(self) -> float:
        """Largest stable velocity-Verlet step [s] for the current contact network.

        The largest eigenvalue lambda of M^-1/2 K M^-1/2 (:meth:`stiffness_operator`) by
        Lanczos iteration (scipy's eigsh; dense for tiny systems), where the Gershgorin bound
        (:meth:`stability_bound_gershgorin`) only bounds it from above: on the paper's settled
        deposit the two differ by DOC_GERSHGORIN_RATIO. A damped oscillator under leapfrog is
        stable for w dt < 2 (sqrt(1 + z^2) - z), z the largest contact damping ratio. Never
        below one isolated contact of the stiffest pair (w^2 = k / m_eff, m_eff = m / 2), so a
        deposit with no contacts yet (or a test of one grain) still gets a finite limit."""
        k, m = self.stiffness_operator()
        scale = 1.0 / np.sqrt(m)
        op = k.multiply(scale[:, None]).multiply(scale[None, :]).tocsr()
        if op.shape[0] <= 60:
            lam = float(np.linalg.eigvalsh(op.toarray())[-1])
        else:
            from scipy.sparse.linalg import eigsh

            # A fixed start vector: without one ARPACK draws it from a generator whose state each
            # call advances, and the limit (the step, where it binds) differed in its 15th digit
            # with what ran before in the process. Not numpy's random generator: drawn inside the
            # soil FMU's instantiation on the paper's deposit it crashed the host (segfault in
            # fmi2Instantiate, three times of three; monolithic and small deposits ran; one run
            # with the draw restored, a day later, completed: the cause is not known).
            v0 = np.ones(op.shape[0])
            lam = float(eigsh(op, k=1, which="LA", tol=1e-8, v0=v0, return_eigenvectors=False)[0])
        lam = max(lam, 2.0 * float(self.kn.max()) / float(self.mass.min()))
        zeta = float(self.beta.max())
        return 2.0 * (math.sqrt(1.0 + zeta**2) - zeta) / math.sqrt(lam)

    def stability_bound_gershgorin(self) -> float:
        """A safe (low) velocity-Verlet step bound [s] for the current contact network: the
        Gershgorin bound on the mass-normalised contact stiffness (normal springs, and
        tangential springs with their rotational coupling when friction is on):
        lambda_max <= max_p sum_c k_c |b_p| sum_q |b_q| / sqrt(M_p M_q). A damped oscillator
        under leapfrog is stable for w dt < 2 (sqrt(1 + z^2) - z), z the largest contact
        damping ratio.
        """
        n = self.n
        rows = np.zeros(3 * n)  # x, y, theta of each grain
        i, j, nvec, _ = self.contact_pairs()
        a, b = self.mat[i], self.mat[j]
        sm = np.sqrt(self.mass)
        si = np.sqrt(self.inertia)

        def add(k, dofs, coeff, scale):
            w = np.abs(coeff) / scale  # (m, q)
            tot = w.sum(axis=1)
            for q in range(dofs.shape[1]):
                np.add.at(rows, dofs[:, q], k * w[:, q] * tot)

        dofs = np.stack([3 * i, 3 * i + 1, 3 * j, 3 * j + 1], axis=1)
        coeff = np.concatenate([-nvec, nvec], axis=1)
        scale = np.stack([sm[i], sm[i], sm[j], sm[j]], axis=1)
        add(self.kn[a, b], dofs, coeff, scale)
        # Grains within a skin of the base may touch it (a contact that comes and goes).
        wall = self.kn.shape[0] - 1
        near = (self.pos[:, 1] - self.radius - self.base[0] < self.skin).astype(float)
        rows[1::3] += near * self.kn[self.mat, wall] / self.mass
        if self.tangential:
            t = np.stack([-nvec[:, 1], nvec[:, 0]], axis=1)
            dofs_t = np.concatenate([dofs, np.stack([3 * i + 2, 3 * j + 2], axis=1)], axis=1)
            coeff_t = np.concatenate([-t, t, -self.radius[i, None], -self.radius[j, None]], axis=1)
            scale_t = np.concatenate([scale, si[i, None], si[j, None]], axis=1)
            add(self.ks[a, b], dofs_t, coeff_t, scale_t)
            ksw = near * self.ks[self.mat, wall]
            r = self.radius
            w = np.stack([1.0 / sm, r / si], axis=1)
            tot = w.sum(axis=1)
            rows[0::3] += ksw * w[:, 0] * tot
            rows[2::3] += ksw * w[:, 1] * tot
        # Never below one isolated contact of the stiffest pair (w^2 = k / m_eff, m_eff = m / 2):
        # a deposit with no contacts yet (or a test of one grain) still gets a finite limit.
        lam = max(float(rows.max()), 2.0 * float(self.kn.max()) / float(self.mass.min()))
        zeta = float(self.beta.max())
        return 2.0 * (math.sqrt(1.0 + zeta**2) - zeta) / math.sqrt(lam)
