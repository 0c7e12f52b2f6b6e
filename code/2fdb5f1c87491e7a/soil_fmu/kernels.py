"""numba kernels of the 2D DEM: contact law, neighbour list, forces, integrator.

All kernels take plain arrays and scalars (cached kernels freeze globals), and
report trouble by status codes that the Python layer turns into exceptions.

Conventions
-----------
- Grain i: pos[i] = (x, y) [m], vel[i] [m/s], omega[i] [rad/s, counter-clockwise],
  radius[i] [m], mass[i] [kg], inertia[i] [kg m2], mat[i] material (layer) index.
- Pair tables ``kn[a, b]``, ``ks``, ``beta``, ``mu``, ``mu_roll`` (shape (n_mat+1, n_mat+1));
  index n_mat is the rigid base.
- The column is periodic in x with period ``width``; the base is the plane y = base_y.
- Contact i-j: n = (x_j - x_i)/|.|, t = (-n_y, n_x), overlap d = r_i + r_j - |x_j - x_i|
  (= -D_n of eq 2). Normal force magnitude fn = kn d - c_n v_n with c_n = 2 beta sqrt(kn m_eff)
  (eq 4: beta = -ln e / sqrt(pi^2 + ln^2 e)); fn is clipped at 0 (no attraction). Force on
  i is -fn n. Tangential: Cundall-Strack spring, s += v_t dt, f_t = ks s on i along t, capped
  |f_t| <= mu fn (the spring is reset to the cap when sliding). Torques r f_t on both grains.
  Rolling resistance (optional): a rolling spring kr = ks r_eff^2 on the relative rotation,
  capped at mu_roll r_eff fn.
- Integrator: velocity Verlet (kick-drift-kick, the two half kicks between steps done as one);
  forces use the half-step velocity.
"""

import math

import numpy as np
from numba import njit, prange, uint64

from sandframe_common import motion as _motion

STATUS_OK = 0
STATUS_NEIGHBOUR_OVERFLOW = 1
STATUS_NON_FINITE = 2
STATUS_OVERLAP = 3

MOTION_HARMONIC_DISPLACEMENT = _motion.MOTION_HARMONIC_DISPLACEMENT
MOTION_HARMONIC_VELOCITY = _motion.MOTION_HARMONIC_VELOCITY
MOTION_HARMONIC_ACCELERATION = _motion.MOTION_HARMONIC_ACCELERATION
MOTION_CONSTANT_ACCELERATION = _motion.MOTION_CONSTANT_ACCELERATION  # held over the call

# The closed forms are written once (sandframe_common.motion) and compiled here.
_harmonic_motion = njit(cache=True, inline="always", error_model="numpy")(_motion.harmonic_motion)


@njit(cache=True, error_model="numpy")
def base_motion(kind, amp, omega_f, t_ramp, t, base):
    """Base (y, v, a) at time t for the analytic kinds (amplitude ramped over ``t_ramp`` [s],
    0 = none); ``base`` holds the integrated state for MOTION_CONSTANT_ACCELERATION and is
    returned unchanged for it."""
    if kind == MOTION_CONSTANT_ACCELERATION:
        return base[0], base[1], base[2]
    return _harmonic_motion(kind, amp, omega_f, t, t_ramp)


@njit(cache=True, inline="always", error_model="numpy")
def min_image(dx, width):
    """Minimum-image x separation in a periodic column of ``width`` [m]."""
    return dx - width * math.floor(dx / width + 0.5)


# --- neighbour list -------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def build_neighbours(pos, radius, width, cutoff_extra, nb_start, nb_j, capacity):
    """Half neighbour list (j > i) of pairs closer than r_i + r_j + cutoff_extra.

    Cell list over the periodic x and the occupied y range: O(N) time and memory.
    Fills ``nb_start`` (n+1,) and ``nb_j`` (capacity,) CSR-style and returns the number of
    pairs, or -(needed) if ``capacity`` is too small (nothing valid is written then).
    """
    n = pos.shape[0]
    rmax = 0.0
    ymin, ymax = 1e300, -1e300
    for i in range(n):
        rmax = max(rmax, radius[i])
        ymin = min(ymin, pos[i, 1])
        ymax = max(ymax, pos[i, 1])
    cell = 2.0 * rmax + cutoff_extra
    nx = int(width / cell)
    if nx < 3:
        nx = 1  # narrow column: one cell across, the minimum image finds every pair once
    ny = max(1, int((ymax - ymin) / cell) + 1)
    cw = width / nx
    count = np.zeros(nx * ny + 1, np.int64)
    cell_of = np.empty(n, np.int64)
    for i in range(n):
        cx = int((pos[i, 0] - width * math.floor(pos[i, 0] / width)) / cw)
        cx = min(max(cx, 0), nx - 1)
        cy = min(max(int((pos[i, 1] - ymin) / cell), 0), ny - 1)
        c = cy * nx + cx
        cell_of[i] = c
        count[c + 1] += 1
    for c in range(nx * ny):
        count[c + 1] += count[c]
    order = np.empty(n, np.int64)
    fill = count[:-1].copy()
    for i in range(n):
        c = cell_of[i]
        order[fill[c]] = i
        fill[c] += 1
    xs = np.empty(3, np.int64)
    total = 0
    for i_ in range(n):
        i = uint64(i_)
        nb_start[i] = total
        c = cell_of[i]
        cx, cy = c % nx, c // nx
        nxs = 1 if nx == 1 else 3
        if nx == 1:
            xs[0] = 0
        else:
            xs[0], xs[1], xs[2] = (cx - 1) % nx, cx, (cx + 1) % nx
        for dy in range(-1, 2):
            yy = cy + dy
            if yy < 0 or yy >= ny:
                continue
            for a in range(nxs):
                cc = uint64(yy * nx + xs[a])  # unsigned indices: no wrap-around (see _grain_contacts)
                for q in range(count[cc], count[cc + uint64(1)]):
                    j = uint64(order[uint64(q)])
                    if j <= i:
                        continue
                    dx = min_image(pos[j, 0] - pos[i, 0], width)
                    dyy = pos[j, 1] - pos[i, 1]
                    lim = radius[i] + radius[j] + cutoff_extra
                    if dx * dx + dyy * dyy < lim * lim:
                        if total < capacity:
                            nb_j[total] = j
                        total += 1
    nb_start[n] = total
    if total > capacity:
        return -total
    return total


@njit(cache=True, error_model="numpy")
def transfer_history(n, old_start, old_j, old_hist, new_start, new_j, new_hist):
    """Carry each pair's contact history (columns of ``*_hist``) over a list rebuild."""
    for i in range(n):
        for p in range(new_start[i], new_start[i + 1]):
            j = new_j[p]
            for h in range(new_hist.shape[1]):
                new_hist[p, h] = 0.0
            for q in range(old_start[i], old_start[i + 1]):
                if old_j[q] == j:
                    for h in range(new_hist.shape[1]):
                        new_hist[p, h] = old_hist[q, h]
                    break


# --- forces ---------------------------------------------------------------------------------


# Columns of a listed pair's coefficient row (pair_coefficients).
PAIR_CN = 0  # dashpot c_n = 2 beta sqrt(kn m_eff) [N s/m] (eq 4)
PAIR_KN = 1  # normal stiffness [N/m]
PAIR_KS = 2  # tangential stiffness [N/m]
PAIR_SLIP = 3  # mu / k_s [m/N]: the tangential spring's largest stretch per newton of normal force
PAIR_COLUMNS = 4


@njit(cache=True, inline="always", error_model="numpy")
def slip_per_newton(mu, ks):
    """mu / k_s [m/N]: the tangential spring's stretch at the Coulomb cap per newton of normal
    force (0 without a tangential spring, which then carries no force)."""
    return mu / ks if ks > 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def pair_coefficients(nb_start, nb_j, mass, mat, tables, coef):
    """Each listed pair's coefficient row (PAIR_* columns) from the pair tables
    (kn, ks, beta, mu, mu_roll).

    Computed once per list rebuild: the dashpot's square root and division, and the pair's
    materials and table look-ups, come off every contact evaluation (the pass reads one row
    per pair; performance log, "Unsigned indices, pair rows")."""
    kn_t, ks_t, beta_t, mu_t, mur_t = tables
    n = mass.shape[0]
    for i in range(n):
        for p in range(nb_start[i], nb_start[i + 1]):
            j = nb_j[p]
            a, b = mat[i], mat[j]
            meff = mass[i] * mass[j] / (mass[i] + mass[j])
            coef[p, PAIR_CN] = 2.0 * beta_t[a, b] * math.sqrt(kn_t[a, b] * meff)
            coef[p, PAIR_KN] = kn_t[a, b]
            coef[p, PAIR_KS] = ks_t[a, b]
            coef[p, PAIR_SLIP] = slip_per_newton(mu_t[a, b], ks_t[a, b])


@njit(cache=True, error_model="numpy")
def wall_damping(mass, mat, kn_t, beta_t, cn_wall):
    """Dashpot coefficient of each grain against the rigid base (m_eff = m_i)."""
    wall = kn_t.shape[0] - 1
    for i in range(mass.shape[0]):
        a = mat[i]
        cn_wall[i] = 2.0 * beta_t[a, wall] * math.sqrt(kn_t[a, wall] * mass[i])


# The contact law and force passes may assume finite values and reassociate (not the
# integrator, whose finite-checks must stay): measured faster on the 4000-grain deposit (the
# performance log); the DEM tests (closed-form collisions, brute force to 1e-11, energy, chain
# modes) run on this same code. sqrt stays exact.
# Named slots of a force pass's statistics (N_FORCE_STATS,), filled by compute_forces.
FORCE_MAX_OVERLAP = 0  # largest overlap / radius [-]
FORCE_BASE_FORCE = 1  # total normal force of the grains on the base [N]
FORCE_CONTACTS = 2  # contacts (pairs in touch and grains on the base)
FORCE_SPRINGS = 3  # energy in the contact springs [J] (compute_forces*; run_steps: STAT_SPRINGS)
FORCE_DISP2 = 4  # largest squared drift since the list build, where the pass drifted (_force_pass)
FORCE_REACH = 5  # per chunk only (cstats): the last row the chunk adds into (chunk_reach)
FORCE_MOMENTUM_X = 6  # sum m v of the rows the pass kicked, at their new velocities [kg m/s]
FORCE_MOMENTUM_Y = 7  # (the frame's work over the next drift: kernels.run_steps)
N_FORCE_STATS = 8

CONTACT_FASTMATH = {"nnan", "ninf", "nsz", "arcp", "contract", "reassoc"}


@njit(cache=True, inline="always", error_model="numpy", fastmath=CONTACT_FASTMATH)
def _contact(
    overlap, nx, ny, vrx, vry, wsum, wrel, reff, kn, cn, ks, slip, mu_roll, hist, p, dt, tangential, rolling
):
    """One contact seen from grain i: (fx, fy, torque_i, torque_j, fn, rolling moment).

    vr = v_j - v_i (translational), wsum = omega_i r_i + omega_j r_j, wrel = omega_j - omega_i;
    hist[p] holds the tangential spring [m] and the rolling spring [rad]; slip = mu / k_s
    (:func:`slip_per_newton`).

    Coulomb's cap |k_s s| <= mu fn is applied to the spring's stretch, |s| <= (mu / k_s) fn, as
    a clamp: a min and a max, no branch and no division. Taken as a branch (the force capped,
    the stretch set back to ft / k_s), its condition came last in the contact's longest chain
    of arithmetic (square root, division, normal force), so each misprediction - a contact
    starting or ending to slide - cost that whole chain again: 1.11-1.15x on the shaken default
    deposit's whole step without it (benchmarks/ab_trees.py). A contact that does not slide
    gives the same bits either way; a sliding one's force is mu fn to round-off."""
    vn = vrx * nx + vry * ny
    fn = kn * overlap - cn * vn
    if fn < 0.0:
        fn = 0.0
    fx = -fn * nx
    fy = -fn * ny
    ti = 0.0
    tj = 0.0
    if tangential:
        tx, ty = -ny, nx
        vt = vrx * tx + vry * ty - wsum
        s_cap = slip * fn
        s = min(max(hist[p, 0] + vt * dt, -s_cap), s_cap)
        ft = ks * s
        hist[p, 0] = s
        fx += ft * tx
        fy += ft * ty
        ti = ft
        tj = ft
        if rolling:
            kr = ks * reff * reff
            th = hist[p, 1] + wrel * dt
            m_r = kr * th
            cap_r = mu_roll * reff * fn
            if abs(m_r) > cap_r:
                m_r = math.copysign(cap_r, m_r)
                th = m_r / kr if kr > 0.0 else 0.0
            hist[p, 1] = th
            return fx, fy, ti, tj, fn, m_r
    return fx, fy, ti, tj, fn, 0.0


# Within a kernel call the grains live in one packed row each, (x, y, vx, vy, omega, r, 1/m, I),
# and their forces in one accumulator row each, (fx, fy, torque): in the force pass a neighbour
# costs one cache line to read and one to write, where separate arrays cost seven (pos, vel,
# omega, radius, mat, force, torque), and the integrator's sweep touches three lines a grain
# (packed, accumulator, list reference) instead of eight arrays. A call packs the arrays at its
# start (Python may have changed them) and writes them back at its end.
PACK_COLUMNS = 8  # x, y, vx, vy, omega, r, 1/m, inertia: a row is one 64-byte line
ACC_COLUMNS = 4  # fx, fy, torque, unused


@njit(cache=True, inline="always", error_model="numpy")
def pack_grains(grains, packed):
    """The packed rows (PACK_COLUMNS) from the grain arrays (the start of a kernel call)."""
    pos, vel, omega, force, torque, radius, mass, inertia, mat = grains
    for i in range(pos.shape[0]):
        packed[i, 0] = pos[i, 0]
        packed[i, 1] = pos[i, 1]
        packed[i, 2] = vel[i, 0]
        packed[i, 3] = vel[i, 1]
        packed[i, 4] = omega[i]
        packed[i, 5] = radius[i]
        packed[i, 6] = 1.0 / mass[i]
        packed[i, 7] = inertia[i]


@njit(cache=True, inline="always", error_model="numpy")
def unpack_grains(packed, grains):
    """The grains' positions, velocities and spins from the packed rows (the end of a call, a
    list rebuild)."""
    pos, vel, omega, force, torque, radius, mass, inertia, mat = grains
    for i in range(pos.shape[0]):
        pos[i, 0] = packed[i, 0]
        pos[i, 1] = packed[i, 1]
        vel[i, 0] = packed[i, 2]
        vel[i, 1] = packed[i, 3]
        omega[i] = packed[i, 4]


@njit(cache=True, inline="always", error_model="numpy")
def unpack_forces(A, force, torque):
    """The grains' force (n, 2) and torque (n,) from accumulator rows A (n, ACC_COLUMNS)."""
    for i in range(A.shape[0]):
        force[i, 0] = A[i, 0]
        force[i, 1] = A[i, 1]
        torque[i] = A[i, 2]


@njit(cache=True, inline="always", error_model="numpy")
def load_forces(force, torque, A):
    """Accumulator rows A from the grains' force and torque (the start of a kernel call)."""
    for i in range(A.shape[0]):
        A[i, 0] = force[i, 0]
        A[i, 1] = force[i, 1]
        A[i, 2] = torque[i]


@njit(cache=True, inline="always", error_model="numpy", fastmath=CONTACT_FASTMATH)
def _grain_contacts(
    lo, hi, S, A, mat, kn_t, ks_t, mu_t, mur_t, width, base_y, base_v, nb_start, nb_j, nb_hist, nb_coef,
    wall_hist, wall_cn, dt, tangential, rolling, finish_from, A0, mass, gx, gy, kick, damping, ref_pos, track,
):  # fmt: skip
    """The listed pairs and the base contact of grains lo..hi-1, added into the accumulator rows
    A (n, ACC_COLUMNS); returns (largest overlap / radius, normal force on the base [N],
    contacts, largest squared drift of the rows finished). The springs' energy is not summed
    here: it is wanted once per kernel call, not once per step (:func:`spring_energy`; with the
    pair rows 1.06-1.13x on the whole step). Grain i's own terms are summed in registers and
    added to its row once: the rows of j > i are written as each pair comes. The one-thread and
    the threaded passes both run this, so a chunk sums the same terms in the same order either
    way.

    ``finish_from`` (the threaded pass; the one-thread pass gives ``hi``: none): the rows from
    there on get nothing from another chunk (all of the first chunk's; of a later chunk those
    above the earlier chunks' reach, chunk_reach), so grain i's row is final once its own terms
    are in - the list is a half list (j > i): the grains after it add only into rows after
    theirs, and read only those - and it is finished at once (:func:`_finish_row`: damped, and
    with ``kick`` > 0 kicked and drifted into the next step) into A0 (acc[0]; a later chunk's
    row there is its sum onto gravity, as the chunks' sum gives it). So a thread finishes its
    rows as it goes, and the second parallel region has only the rows near a chunk's start."""
    wall = kn_t.shape[0] - 1
    inv_w = 1.0 / width
    half_w = 0.5 * width
    max_ratio = 0.0
    base_force = 0.0
    n_contacts = 0
    disp2 = 0.0
    px = 0.0
    py = 0.0
    for i_ in range(lo, hi):
        # Unsigned indices: numba wraps a signed index that might be negative (a compare and a
        # select on every array access); an unsigned one it uses as it is (performance log,
        # "Unsigned indices, pair rows").
        i = uint64(i_)
        xi, yi = S[i, 0], S[i, 1]
        vxi, vyi = S[i, 2], S[i, 3]
        wi, ri = S[i, 4], S[i, 5]
        a = uint64(mat[i])
        fxi = 0.0
        fyi = 0.0
        tqi = 0.0
        for p_ in range(nb_start[i], nb_start[i + uint64(1)]):
            p = uint64(p_)
            j = uint64(nb_j[p])
            dx = S[j, 0] - xi
            if dx > half_w or dx < -half_w:  # the minimum image, floor only for the few that cross
                dx -= width * math.floor(dx * inv_w + 0.5)
            dy = S[j, 1] - yi
            rj = S[j, 5]
            d2 = dx * dx + dy * dy
            rs = ri + rj
            if d2 >= rs * rs:
                nb_hist[p, 0] = 0.0
                if rolling:
                    nb_hist[p, 1] = 0.0
                continue
            d = math.sqrt(d2)
            inv_d = 1.0 / d
            overlap = rs - d
            fx, fy, ti, tj, fn, m_r = _contact(
                overlap,
                dx * inv_d,
                dy * inv_d,
                S[j, 2] - vxi,
                S[j, 3] - vyi,
                wi * ri + S[j, 4] * rj,
                S[j, 4] - wi,
                ri * rj / rs if rolling else 0.0,
                nb_coef[p, PAIR_KN],
                nb_coef[p, PAIR_CN],
                nb_coef[p, PAIR_KS],
                nb_coef[p, PAIR_SLIP],
                mur_t[a, uint64(mat[j])] if rolling else 0.0,
                nb_hist,
                p,
                dt,
                tangential,
                rolling,
            )
            fxi += fx
            fyi += fy
            A[j, 0] -= fx
            A[j, 1] -= fy
            if tangential:
                tqi += ri * ti + m_r
                A[j, 2] += rj * tj - m_r
            n_contacts += 1
            rmin = min(ri, rj)
            if overlap > max_ratio * rmin:
                max_ratio = overlap / rmin
        # The base: a rigid plane below, n = (0, -1), contact point velocity (0, base_v).
        overlap = ri - (yi - base_y)
        if overlap > 0.0:
            fx, fy, ti, tj, fn, m_r = _contact(
                overlap,
                0.0,
                -1.0,
                -vxi,
                base_v - vyi,
                wi * ri,
                -wi,
                ri,
                kn_t[a, wall],
                wall_cn[i],
                ks_t[a, wall],
                slip_per_newton(mu_t[a, wall], ks_t[a, wall]),
                mur_t[a, wall],
                wall_hist,
                i,
                dt,
                tangential,
                rolling,
            )
            fxi += fx
            fyi += fy
            if tangential:
                tqi += ri * ti + m_r
            base_force += fn
            n_contacts += 1
            if overlap > max_ratio * ri:
                max_ratio = overlap / ri
        else:
            wall_hist[i, 0] = 0.0
            wall_hist[i, 1] = 0.0
        A[i, 0] += fxi
        A[i, 1] += fyi
        A[i, 2] += tqi
        if i_ >= finish_from:
            row = _finish_row(A[i, 0], A[i, 1], A[i, 2], xi, yi, vxi, vyi, wi, S[i, 6], S[i, 7],
                              ref_pos[i, 0], ref_pos[i, 1], kick, dt, damping, tangential, lo > 0,
                              mass[i], gx, gy)  # fmt: skip
            disp2 = max(disp2, _store_row(S, A0, i, row))
            if track:  # a moving frame's work needs the kicked rows' momentum (a constant: compiled out)
                px += mass[i] * S[i, 2]
                py += mass[i] * S[i, 3]
    return max_ratio, base_force, n_contacts, disp2, px, py


@njit(cache=True, error_model="numpy", fastmath=False)  # explicit: else inherited from the pass
def _finish_row(
    fx, fy, tq, x, y, vx, vy, w, inv_m, inertia, ref_x, ref_y, kick, dt, damping, tangential, onto_gravity,
    mass, gx, gy,
):  # fmt: skip
    """A grain's force (fx, fy, tq) is final (``onto_gravity``: a later chunk's terms, which
    the chunks' sum adds onto chunk 0's row, here gravity alone: 0 + fx, -m g + fy, 0 + tq):
    damp it (Cundall's non-viscous damping, F -= damping |F| sign(v) per component: settling
    only) and with ``kick`` > 0 kick and drift the grain (v += kick F/m, x += dt v); returns
    (fx, fy, tq, x, y, vx, vy, w, squared drift since the list build at ref). Scalars only (an
    array argument costs a reference count per call) and not fastmath: plain IEEE operations,
    the same bits from the fastmath pass, from :func:`_finish_rows` and as the separate sweeps
    (_kick_drift) gave them."""
    if onto_gravity:
        fx = (0.0 - mass * gx) + fx
        fy = -mass * gy + fy
        tq = 0.0 + tq
    if damping > 0.0:
        if vx != 0.0:
            fx -= damping * abs(fx) * math.copysign(1.0, vx)
        if vy != 0.0:
            fy -= damping * abs(fy) * math.copysign(1.0, vy)
        if w != 0.0:
            tq -= damping * abs(tq) * math.copysign(1.0, w)
    if kick > 0.0:
        vx = vx + kick * fx * inv_m
        vy = vy + kick * fy * inv_m
        x = x + dt * vx
        y = y + dt * vy
        if tangential:
            w = w + kick * tq / inertia
        ddx = x - ref_x
        ddy = y - ref_y
        return fx, fy, tq, x, y, vx, vy, w, ddx * ddx + ddy * ddy
    return fx, fy, tq, x, y, vx, vy, w, 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _store_row(S, A, i, row):
    """Write a :func:`_finish_row` result into row i of the packed rows S and the forces A."""
    fx, fy, tq, x, y, vx, vy, w, d2 = row
    A[i, 0] = fx
    A[i, 1] = fy
    A[i, 2] = tq
    S[i, 0] = x
    S[i, 1] = y
    S[i, 2] = vx
    S[i, 3] = vy
    S[i, 4] = w
    return d2


@njit(cache=True, error_model="numpy", fastmath=False)  # explicit: not inherited from the pass
def _finish_rows(lo, hi, acc, c, cstats, mass, gx, gy, S, kick, dt, damping, tangential, ref_pos, track):
    """Rows lo..hi-1 of chunk c, once chunks 0..c are in (the threads: the rows of c >= 1 that
    an earlier chunk adds into; one thread: every row):
    each row the sum of chunks 0..c (((0 + 1) + ...) + c; the chunks after c add nothing to
    them, the list being a half list), a chunk that does not reach the row (cstats'
    FORCE_REACH) counted as the zero it adds (chunk 0 as gravity alone), then
    :func:`_finish_row`; returns the largest squared drift and the rows' momentum (x, y) at
    their new velocities."""
    A0 = acc[0]
    disp2 = 0.0
    px = 0.0
    py = 0.0
    for i_ in range(lo, hi):
        i = uint64(i_)
        if i_ <= cstats[0, FORCE_REACH]:
            sx = A0[i, 0]
            sy = A0[i, 1]
            sq = A0[i, 2]
        else:
            sx = 0.0 - mass[i] * gx
            sy = -mass[i] * gy
            sq = 0.0
        for q in range(1, c + 1):
            if q == c or i_ <= cstats[q, FORCE_REACH]:
                sx += acc[q, i, 0]
                sy += acc[q, i, 1]
                sq += acc[q, i, 2]
        row = _finish_row(sx, sy, sq, S[i, 0], S[i, 1], S[i, 2], S[i, 3], S[i, 4], S[i, 6], S[i, 7],
                          ref_pos[i, 0], ref_pos[i, 1], kick, dt, damping, tangential, False, 0.0,
                          0.0, 0.0)  # fmt: skip
        disp2 = max(disp2, _store_row(S, A0, i, row))
        if track:
            px += mass[i] * S[i, 2]
            py += mass[i] * S[i, 3]
    return disp2, px, py


@njit(cache=True, error_model="numpy")
def chunk_reach(nb_start, nb_j, n, cstats):
    """cstats[c, FORCE_REACH] for each of the cstats.shape[0] chunks of n grains: the last row
    chunk c adds into - its last grain's, or the largest j of its pairs. Chunk c's rows above
    every earlier chunk's reach get nothing from another chunk. Run whenever the list changes
    (a kernel call's start, a rebuild)."""
    n_chunks = cstats.shape[0]
    for c in range(n_chunks):
        lo = c * n // n_chunks
        hi = (c + 1) * n // n_chunks
        r = hi - 1
        for p in range(nb_start[lo], nb_start[hi]):
            r = max(r, nb_j[p])
        cstats[c, FORCE_REACH] = r


@njit(cache=True, inline="always", error_model="numpy")
def _earlier_reach(c, cstats):
    """The last row any chunk before c adds into (-1 for chunk 0)."""
    r = -1.0
    for q in range(c):
        r = max(r, cstats[q, FORCE_REACH])
    return int(r)


@njit(cache=True, error_model="numpy", fastmath=CONTACT_FASTMATH)
def _chunk_contacts(
    lo, hi, S, A, mat, kn_t, ks_t, mu_t, mur_t, width, base_y, base_v, nb_start, nb_j, nb_hist, nb_coef,
    wall_hist, wall_cn, dt, tangential, rolling, finish_from, A0, mass, gx, gy, kick, damping, ref_pos, track,
):  # fmt: skip
    """:func:`_grain_contacts` compiled for the scene's case (constant flags): a frictionless
    scene does no tangential or rolling work at all, a scene without rolling no rolling work, a
    base at rest in its frame (``track`` off) sums no momentum. A compiled call of its own (not
    inlined): the threaded pass calls it in its parallel loop, whose lowering does not keep an
    inlined loop's private sums (the torques came out wrong)."""
    if track:
        if rolling:
            return _grain_contacts(lo, hi, S, A, mat, kn_t, ks_t, mu_t, mur_t, width, base_y, base_v,
                                   nb_start, nb_j, nb_hist, nb_coef, wall_hist, wall_cn, dt, True, True,
                                   finish_from, A0, mass, gx, gy, kick, damping, ref_pos, True)  # fmt: skip
        if tangential:
            return _grain_contacts(lo, hi, S, A, mat, kn_t, ks_t, mu_t, mur_t, width, base_y, base_v,
                                   nb_start, nb_j, nb_hist, nb_coef, wall_hist, wall_cn, dt, True, False,
                                   finish_from, A0, mass, gx, gy, kick, damping, ref_pos, True)  # fmt: skip
        return _grain_contacts(lo, hi, S, A, mat, kn_t, ks_t, mu_t, mur_t, width, base_y, base_v, nb_start,
                               nb_j, nb_hist, nb_coef, wall_hist, wall_cn, dt, False, False, finish_from, A0,
                               mass, gx, gy, kick, damping, ref_pos, True)  # fmt: skip
    if rolling:
        return _grain_contacts(lo, hi, S, A, mat, kn_t, ks_t, mu_t, mur_t, width, base_y, base_v, nb_start,
                               nb_j, nb_hist, nb_coef, wall_hist, wall_cn, dt, True, True, finish_from, A0,
                               mass, gx, gy, kick, damping, ref_pos, False)  # fmt: skip
    if tangential:
        return _grain_contacts(lo, hi, S, A, mat, kn_t, ks_t, mu_t, mur_t, width, base_y, base_v, nb_start,
                               nb_j, nb_hist, nb_coef, wall_hist, wall_cn, dt, True, False, finish_from, A0,
                               mass, gx, gy, kick, damping, ref_pos, False)  # fmt: skip
    return _grain_contacts(lo, hi, S, A, mat, kn_t, ks_t, mu_t, mur_t, width, base_y, base_v, nb_start,
                           nb_j, nb_hist, nb_coef, wall_hist, wall_cn, dt, False, False, finish_from, A0,
                           mass, gx, gy, kick, damping, ref_pos, False)  # fmt: skip


@njit(cache=True, error_model="numpy", fastmath=CONTACT_FASTMATH)
def spring_energy(S, mat, tables, pairs, wall_hist, width, base_y, tangential, rolling):
    """Energy in the contact springs [J] at the packed rows' positions, with the springs' history
    as the last force pass there left it: normal 0.5 kn d^2, tangential 0.5 ks s^2, rolling
    0.5 kr th^2, over the listed pairs in touch and the grains on the base. The energy balance's
    third term, wanted once per kernel call: the force pass does not sum it."""
    kn_t, ks_t, beta_t, mu_t, mur_t = tables
    nb_start, nb_j, nb_hist, nb_coef = pairs
    wall = kn_t.shape[0] - 1
    energy = 0.0
    for i in range(S.shape[0]):
        xi, yi, ri = S[i, 0], S[i, 1], S[i, 5]
        a = mat[i]
        for p in range(nb_start[i], nb_start[i + 1]):
            j = nb_j[p]
            rj = S[j, 5]
            d = math.sqrt(min_image(S[j, 0] - xi, width) ** 2 + (S[j, 1] - yi) ** 2)
            overlap = ri + rj - d
            if overlap <= 0.0:
                continue
            energy += 0.5 * nb_coef[p, PAIR_KN] * overlap * overlap
            if tangential:
                energy += 0.5 * nb_coef[p, PAIR_KS] * nb_hist[p, 0] ** 2
                if rolling:
                    reff = ri * rj / (ri + rj)
                    energy += 0.5 * nb_coef[p, PAIR_KS] * reff * reff * nb_hist[p, 1] ** 2
        overlap = ri - (yi - base_y)
        if overlap > 0.0:
            energy += 0.5 * kn_t[a, wall] * overlap * overlap
            if tangential:
                energy += 0.5 * ks_t[a, wall] * wall_hist[i, 0] ** 2
                if rolling:
                    energy += 0.5 * ks_t[a, wall] * ri * ri * wall_hist[i, 1] ** 2
    return energy


@njit(cache=True, inline="always", error_model="numpy")
def compute_forces(
    grains, tables, pairs, wall, gravity, width, base_y, base_v, dt, tangential, rolling, stats,
    n_chunks, packed, acc,
):  # fmt: skip
    """Contact and gravity forces into the grains' ``force`` (n, 2) and ``torque`` (n,).

    grains : (pos, vel, omega, force, torque, radius, mass, inertia, mat), as in run_steps
    tables : (kn, ks, beta, mu, mu_roll) pair tables; pairs : the live neighbour list
        (start, j, hist, coef: PAIR_* rows); wall : (wall_hist, wall_cn) against the base at height
        ``base_y`` moving at ``base_v``
    stats : (N_FORCE_STATS,) receives the FORCE_* slots: largest overlap / radius, total
        normal force on the base [N] (downward on the base), number of contacts, energy in the
        contact springs [J].
    n_chunks : 1 sums every term onto gravity as it comes; k > 1 sums the grains in k chunks,
        each chunk's terms from zero, then onto gravity chunk after chunk: the sums of
        :func:`compute_forces_parallel` with k chunks, bit for bit, on one thread.
    packed (n, PACK_COLUMNS), acc (>= n_chunks, n, ACC_COLUMNS): work rows, filled here.
    """
    pos, vel, omega, force, torque, radius, mass, inertia, mat = grains
    pack_grains(grains, packed)
    cstats = np.empty((n_chunks, N_FORCE_STATS))  # once per call, not per step
    chunk_reach(pairs[0], pairs[1], pos.shape[0], cstats)
    _serial_forces(packed, grains, tables, pairs, wall, 0.0, gravity, width, base_y, base_v, dt, tangential,
                   rolling, stats, acc, cstats, 0.0, 0.0, packed, False)  # fmt: skip
    stats[FORCE_SPRINGS] = spring_energy(packed, mat, tables, pairs, wall[0], width, base_y, tangential,
                                         rolling)  # fmt: skip
    unpack_forces(acc[0], force, torque)


@njit(cache=True, error_model="numpy")
def _serial_forces(
    S, grains, tables, pairs, wall, gx, gy, width, base_y, base_v, dt, tangential, rolling, stats, acc,
    cstats, kick, damping, ref_pos, track,
):  # fmt: skip
    """The one-thread force pass from packed rows already filled (:func:`compute_forces`), in
    cstats.shape[0] chunks; the forces are left in the accumulator rows acc[0] (fx, fy, torque),
    each row finished (:func:`_finish_row`: damped by ``damping``, kicked and drifted by
    ``kick`` > 0; the largest squared drift in stats[FORCE_DISP2]). Chunk c adds
    into acc[c] (its rows to its reach, chunk_reach: cstats) and its rows are finished after it
    with the chunks before (:func:`_finish_rows`): the sums the threads make
    (:func:`_parallel_forces`), bit for bit."""
    pos, vel, omega, force, torque, radius, mass, inertia, mat = grains
    kn_t, ks_t, beta_t, mu_t, mur_t = tables
    nb_start, nb_j, nb_hist, nb_coef = pairs
    wall_hist, wall_cn = wall
    n = pos.shape[0]
    n_chunks = cstats.shape[0]
    A0 = acc[0]
    max_ratio = 0.0
    base_force = 0.0
    n_contacts = 0
    disp2 = 0.0
    px = 0.0
    py = 0.0
    for c in range(n_chunks):
        lo = c * n // n_chunks
        hi = (c + 1) * n // n_chunks
        B = acc[c]
        _start_rows(B, lo, int(cstats[c, FORCE_REACH]) + 1, mass, gx, gy, c == 0)
        # Each chunk's rows finished after its pass, not in it as the threads finish theirs: the
        # same bits either way, and on one thread finishing in the pass cost time where it gains
        # the threads (their second region shrinks to the rows an earlier chunk reaches into;
        # performance log, "Finished in the pass").
        r, b, k, d, _, _ = _chunk_contacts(lo, hi, S, B, mat, kn_t, ks_t, mu_t, mur_t, width, base_y, base_v,
                                     nb_start, nb_j, nb_hist, nb_coef, wall_hist, wall_cn, dt, tangential,
                                     rolling, hi, A0, mass, gx, gy, kick, damping, ref_pos,
                                     track)  # fmt: skip
        d, qx, qy = _finish_rows(
            lo, hi, acc, c, cstats, mass, gx, gy, S, kick, dt, damping, tangential, ref_pos, track
        )
        max_ratio = max(max_ratio, r)
        base_force += b
        n_contacts += k
        disp2 = max(disp2, d)
        px += qx
        py += qy
    stats[FORCE_MAX_OVERLAP] = max_ratio
    stats[FORCE_BASE_FORCE] = base_force
    stats[FORCE_CONTACTS] = n_contacts
    stats[FORCE_DISP2] = disp2
    stats[FORCE_MOMENTUM_X] = px
    stats[FORCE_MOMENTUM_Y] = py


@njit(cache=True, inline="always", error_model="numpy")
def _start_rows(B, lo, hi, mass, gx, gy, first):
    """Rows lo..hi-1 of a chunk's accumulator at their start: (-m gx, -m gy, 0) for the first
    chunk (gravity, and the pseudo-force of an accelerating frame), zero for a later one."""
    for q_ in range(lo, hi):
        q = uint64(q_)
        B[q, 0] = 0.0 - mass[q] * gx if first else 0.0
        B[q, 1] = -mass[q] * gy if first else 0.0
        B[q, 2] = 0.0


@njit(cache=True, inline="always", error_model="numpy")
def compute_forces_parallel(
    grains, tables, pairs, wall, gravity, width, base_y, base_v, dt, tangential, rolling, stats, buffers
):
    """As :func:`compute_forces`, the grains split in ``acc.shape[0]`` chunks run by threads.

    buffers : (acc (chunks, n, ACC_COLUMNS), packed (n, PACK_COLUMNS), cstats (chunks,
    N_FORCE_STATS)). Each chunk adds into its own accumulator rows (a pair's j may lie in
    another chunk), then they are summed. A pair's history belongs to grain i's row, so no two
    chunks write the same entry.
    """
    pos, vel, omega, force, torque, radius, mass, inertia, mat = grains
    acc, packed, cstats = buffers
    pack_grains(grains, packed)
    chunk_reach(pairs[0], pairs[1], pos.shape[0], cstats)
    _parallel_call(packed, grains, tables, pairs, wall, 0.0, gravity, width, base_y, base_v, dt, tangential,
                   rolling, stats, acc, cstats, 0.0, 0.0, packed, False)  # fmt: skip
    stats[FORCE_SPRINGS] = spring_energy(packed, mat, tables, pairs, wall[0], width, base_y, tangential,
                                         rolling)  # fmt: skip
    unpack_forces(acc[0], force, torque)


@njit(cache=True, inline="always", error_model="numpy")
def _parallel_call(
    S, grains, tables, pairs, wall, gx, gy, width, base_y, base_v, dt, tangential, rolling, stats, acc,
    cstats, kick, damping, ref_pos, track,
):  # fmt: skip
    """:func:`_parallel_forces` with the bundles unpacked."""
    pos, vel, omega, force, torque, radius, mass, inertia, mat = grains
    kn_t, ks_t, beta_t, mu_t, mur_t = tables
    nb_start, nb_j, nb_hist, nb_coef = pairs
    wall_hist, wall_cn = wall
    _parallel_forces(S, mass, mat, kn_t, ks_t, mu_t, mur_t, gx, gy, width, base_y, base_v, nb_start, nb_j,
                     nb_hist, nb_coef, wall_hist, wall_cn, dt, tangential, rolling, stats, acc, cstats, kick,
                     damping, ref_pos, track)  # fmt: skip


@njit(cache=True, parallel=True, error_model="numpy")
def _parallel_forces(
    S, mass, mat, kn_t, ks_t, mu_t, mur_t, gx, gy, width, base_y, base_v, nb_start, nb_j, nb_hist, nb_coef,
    wall_hist, wall_cn, dt, tangential, rolling, stats, acc, cstats, kick, damping, ref_pos, track,
):  # fmt: skip
    """The threaded force pass from packed rows already filled, one chunk per thread, each row
    finished as :func:`_serial_forces` finishes it, in two parallel regions: the chunks'
    contacts, the first chunk finishing its rows as it goes (no other chunk adds into them),
    then each other chunk's rows summed and finished by its own thread. Flat arrays,
    not the bundles: arrays unpacked from a tuple inside a parallel function lost the writes of
    its parallel loops (the torques came back zero; numba 0.6x)."""
    n = S.shape[0]
    n_chunks = acc.shape[0]
    A0 = acc[0]
    for c in prange(n_chunks):
        A = acc[c]
        lo = c * n // n_chunks
        _start_rows(A, lo, int(cstats[c, FORCE_REACH]) + 1, mass, gx, gy, c == 0)
        r, b, k, d, qx, qy = _chunk_contacts(lo, (c + 1) * n // n_chunks, S, A, mat, kn_t, ks_t, mu_t, mur_t,
                                             width, base_y, base_v, nb_start, nb_j, nb_hist, nb_coef,
                                             wall_hist, wall_cn, dt, tangential, rolling,
                                             max(lo, _earlier_reach(c, cstats) + 1), A0, mass, gx, gy, kick,
                                             damping, ref_pos, track)  # fmt: skip
        cstats[c, FORCE_MAX_OVERLAP] = r
        cstats[c, FORCE_BASE_FORCE] = b
        cstats[c, FORCE_CONTACTS] = k
        cstats[c, FORCE_DISP2] = d
        cstats[c, FORCE_MOMENTUM_X] = qx
        cstats[c, FORCE_MOMENTUM_Y] = qy
    # The rows of chunk c that an earlier chunk reaches into (a row or so of the deposit: the
    # grains are numbered from the base up), finished by the thread that ran the chunk (prange's
    # static schedule gives chunk c to thread c in both regions): they stay in its core's cache.
    for c in prange(n_chunks):
        lo = c * n // n_chunks
        earlier = _earlier_reach(c, cstats)
        if c > 0 and earlier >= lo:
            d, qx, qy = _finish_rows(lo, min((c + 1) * n // n_chunks, earlier + 1), acc, c, cstats, mass, gx,
                                     gy, S, kick, dt, damping, tangential, ref_pos, track)  # fmt: skip
            cstats[c, FORCE_DISP2] = max(cstats[c, FORCE_DISP2], d)
            cstats[c, FORCE_MOMENTUM_X] += qx
            cstats[c, FORCE_MOMENTUM_Y] += qy
    stats[FORCE_MAX_OVERLAP] = 0.0
    stats[FORCE_BASE_FORCE] = 0.0
    stats[FORCE_CONTACTS] = 0.0
    stats[FORCE_DISP2] = 0.0
    stats[FORCE_MOMENTUM_X] = 0.0
    stats[FORCE_MOMENTUM_Y] = 0.0
    for c in range(n_chunks):
        stats[FORCE_MAX_OVERLAP] = max(stats[FORCE_MAX_OVERLAP], cstats[c, FORCE_MAX_OVERLAP])
        stats[FORCE_BASE_FORCE] += cstats[c, FORCE_BASE_FORCE]
        stats[FORCE_CONTACTS] += cstats[c, FORCE_CONTACTS]
        stats[FORCE_DISP2] = max(stats[FORCE_DISP2], cstats[c, FORCE_DISP2])
        stats[FORCE_MOMENTUM_X] += cstats[c, FORCE_MOMENTUM_X]
        stats[FORCE_MOMENTUM_Y] += cstats[c, FORCE_MOMENTUM_Y]


# --- time stepping --------------------------------------------------------------------------

# Named slots of ``stats`` (N_STATS,), filled by run_steps.
STAT_MAX_OVERLAP = 0  # largest overlap / radius seen [-]
STAT_BASE_FORCE = 1  # mean normal force of the grains on the base over the steps [N]
STAT_CONTACTS = 2  # contacts at the end (on overflow: the list size needed)
STAT_REBUILDS = 3  # neighbour-list rebuilds
STAT_BASE_WORK = 4  # work of the base on the grains [J]
STAT_KINETIC = 5  # kinetic energy at the end [J]
STAT_GRAVITY = 6  # gravitational energy at the end [J]
STAT_SPRINGS = 7  # contact-spring energy at the end [J]
STAT_CONTACT_STEPS = 8  # contacts summed over the steps (the call's work: soil_fmu.threads.work_ns)
STAT_FRAME_WORK = 9  # work of the moving frame's pseudo-force on the grains [J] (0 without one)
N_STATS = 10
# Slots of ``out_status`` (2,).
STATUS_CODE = 0
STATUS_STEPS = 1
# Slots of the force pass's own statistics (compute_forces' ``stats``, 4).


@njit(cache=True, inline="always", error_model="numpy")
def _kick_drift(S, A, kick, dt, tangential, ref_pos):
    """v += kick F/m, x += dt v (and the spins' kick) on the packed rows S with the forces in
    accumulator rows A (a call's opening half kick; later kicks the force pass makes, with the
    same :func:`_finish_row`); returns the largest squared displacement since the last list build."""
    disp2 = 0.0
    for i_ in range(S.shape[0]):
        i = uint64(i_)
        row = _finish_row(A[i, 0], A[i, 1], A[i, 2], S[i, 0], S[i, 1], S[i, 2], S[i, 3], S[i, 4], S[i, 6],
                          S[i, 7], ref_pos[i, 0], ref_pos[i, 1], kick, dt, 0.0, tangential, False, 0.0,
                          0.0, 0.0)  # fmt: skip
        disp2 = max(disp2, _store_row(S, A, i, row))
    return disp2


@njit(cache=True, inline="always", error_model="numpy")
def _undo_drift(S, A, dt, half, tangential):
    """Take back this step's drift and a kick of ``half``: half a kick, velocities synchronised
    again whichever kick the step began with (the caller then grows the list buffers and
    resumes); the whole kick, the step as it began (a step that stops the run)."""
    for i in range(S.shape[0]):
        S[i, 0] -= dt * S[i, 2]
        S[i, 1] -= dt * S[i, 3]
        S[i, 2] -= half * A[i, 0] * S[i, 6]
        S[i, 3] -= half * A[i, 1] * S[i, 6]
        if tangential:
            S[i, 4] -= half * A[i, 2] / S[i, 7]


@njit(cache=True, inline="always", error_model="numpy")
def _rebuild(grains, packed, tables, lists, width, skin, capacity):
    """Build the other list buffer, carry the contact history over, fill its pair coefficients
    and make it live; returns the pair count, or -(pairs needed) if the buffers are too small."""
    pos, vel, omega, force, torque, radius, mass, inertia, mat = grains
    unpack_grains(packed, grains)  # the list is built from the arrays (a rebuild is rare)
    bufs_start, bufs_j, bufs_hist, bufs_coef, current, ref_pos = lists
    cur = current[0]
    other = 1 - cur
    cnt = build_neighbours(pos, radius, width, skin, bufs_start[other], bufs_j[other], capacity)
    if cnt < 0:
        return cnt
    n = pos.shape[0]
    transfer_history(n, bufs_start[cur], bufs_j[cur], bufs_hist[cur], bufs_start[other], bufs_j[other],
                     bufs_hist[other])  # fmt: skip
    pair_coefficients(bufs_start[other], bufs_j[other], mass, mat, tables, bufs_coef[other])
    current[0] = other
    for i in range(n):
        ref_pos[i, 0] = pos[i, 0]
        ref_pos[i, 1] = pos[i, 1]
    return cnt


@njit(cache=True, inline="always", error_model="numpy")
def _advance_base(motion, base, t, dt):
    """Base state at t + dt into ``base`` (y, v, a); returns (y at t + dt, v at mid-step)."""
    motion_kind, amp, omega_f, t_ramp = motion
    half = 0.5 * dt
    if motion_kind == MOTION_CONSTANT_ACCELERATION:
        v_half = base[1] + half * base[2]
        base[0] += dt * v_half
        base[1] = v_half + half * base[2]
        return base[0], v_half
    _, v_half, _ = base_motion(motion_kind, amp, omega_f, t_ramp, t + half, base)
    yb, vb, ab = base_motion(motion_kind, amp, omega_f, t_ramp, t + dt, base)
    base[0], base[1], base[2] = yb, vb, ab
    return yb, v_half


@njit(cache=True, inline="always", error_model="numpy")
def _frame_kick(S, A, mass, dgx, dgy):
    """Forces A of a force pass made in a frame accelerating at (gx, gy) made those of one at
    (gx + dgx, gy + dgy): a held acceleration that changed since (the call's opening kick; the
    fixed grains' rows do not matter, their inverse mass is 0)."""
    for i in range(S.shape[0]):
        A[i, 0] -= mass[i] * dgx
        A[i, 1] -= mass[i] * dgy


@njit(cache=True, inline="always", error_model="numpy")
def _fix_grains(S, fixed):
    """The fixed grains (a rough base) as bodies of infinite mass and inertia in the packed
    rows: a kick leaves them at rest, as they are in the base's frame."""
    for q in range(fixed.shape[0]):
        i = fixed[q]
        S[i, 6] = 0.0
        S[i, 7] = math.inf


@njit(cache=True, inline="always", error_model="numpy")
def _momentum(S, mass):
    """(sum m vx, sum m vy) of the packed rows [kg m/s] (the fixed grains are at rest)."""
    px = 0.0
    py = 0.0
    for i in range(S.shape[0]):
        px += mass[i] * S[i, 2]
        py += mass[i] * S[i, 3]
    return px, py


@njit(cache=True, inline="always", error_model="numpy")
def current_list(lists):
    """(start, j, hist, coef) of the live buffer of ``lists`` (see run_steps)."""
    bufs_start, bufs_j, bufs_hist, bufs_coef, current, ref_pos = lists
    cur = current[0]
    return (bufs_start[cur], bufs_j[cur], bufs_hist[cur], bufs_coef[cur])


@njit(cache=True, inline="always", error_model="numpy")
def _force_pass(
    grains, tables, lists, wall, gx, gy, width, base_y, base_v, dt, tangential, rolling, scratch, kick,
    local_damping, track=False,
):  # fmt: skip
    """Forces at the new positions (the packed rows are current), serial or threaded (by the
    scratch buffers' chunk count), each grain's locally damped when ``local_damping`` > 0 and,
    with ``kick`` > 0, the next step's kick and drift made as its row is final (the largest
    squared drift since the list build in fstats[FORCE_DISP2])."""
    acc, packed, cstats, fstats, threaded = scratch
    pairs = current_list(lists)
    if acc.shape[0] > 1 and threaded[0] != 0:
        _parallel_call(packed, grains, tables, pairs, wall, gx, gy, width, base_y, base_v, dt, tangential,
                       rolling, fstats, acc, cstats, kick, local_damping, lists[5], track)  # fmt: skip
    else:  # one chunk, or the same chunks on this thread: the same bits as the threads give
        _serial_forces(packed, grains, tables, pairs, wall, gx, gy, width, base_y, base_v, dt, tangential,
                       rolling, fstats, acc, cstats, kick, local_damping, lists[5], track)  # fmt: skip


@njit(cache=True, inline="always", error_model="numpy")
def _closing_kick(S, A, half, tangential):
    for i in range(S.shape[0]):
        im = S[i, 6]
        S[i, 2] += half * A[i, 0] * im
        S[i, 3] += half * A[i, 1] * im
        if tangential:
            S[i, 4] += half * A[i, 2] / S[i, 7]


@njit(cache=True, inline="always", error_model="numpy")
def _energies(grains, gravity):
    """(kinetic, gravitational) energy of the grains [J]."""
    pos, vel, omega, force, torque, radius, mass, inertia, mat = grains
    ke = 0.0
    pe = 0.0
    for i in range(pos.shape[0]):
        ke += 0.5 * (mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2) + inertia[i] * omega[i] ** 2)
        pe += mass[i] * gravity * pos[i, 1]
    return ke, pe


@njit(cache=True, error_model="numpy")
def run_steps(n_steps, t0, dt, grains, tables, lists, wall, motion, base, frame, params, stats, out_status,
              scratch):  # fmt: skip
    """Advance ``n_steps`` velocity-Verlet steps of size ``dt`` from time ``t0``.

    grains : (pos, vel, omega, force, torque, radius, mass, inertia, mat), updated
    tables : (kn, ks, beta, mu, mu_roll) pair tables
    lists : (starts, js, hists, coefs, current, ref_pos): two neighbour-list buffers (index 0/1),
        ``current`` (1,) says which is live (a rebuild, when a grain has moved more than
        skin/2 since the last build, makes the other one live)
    wall : (wall_hist, wall_cn) contact history and dashpots against the base
    motion : (kind, amp, omega_f, t_ramp) of the base; ``base`` (3,) its (y, v, a), updated
    frame : (motion_x, motion_y, base_x, base_y, applied, fixed, active): the base's motion
        simulated in its own frame (the grains' velocities relative to it), as a pseudo-force
        -m a on every grain: ``motion_x`` / ``motion_y`` as ``motion``, their states
        ``base_x`` / ``base_y`` (3,) (x, v, a) updated; ``applied`` (2,) the frame's (ax, ay)
        in the forces now; ``fixed`` (k,) int64 grains fixed to the base (a rough base), at
        rest in the frame; ``active`` 0 leaves all of it out (the plane base moved in y alone,
        the paper's: not one operation more). The plane base (``base``) and the frame's y may
        not both move (the caller's rule).
    params : (gravity, width, skin, capacity, tangential, rolling, local_damping,
        max_overlap_ratio); ``local_damping`` (0..1) is used only while a deposit settles
    stats : (N_STATS,) written at the named STAT_* slots; out_status : (2,) [code, steps done]
    scratch : (acc, packed, cstats, fstats, threaded): the force pass's accumulator and packed
        rows and per-chunk statistics (see compute_forces_parallel; one chunk runs the serial
        pass), its statistics (N_FORCE_STATS,) and (1,) whether threads run the chunks

    Kick and drift: the closing half kick of a step and the next one's opening half kick are
    one kick of dt (the forces did not change between them), made with the next drift by the
    force pass as each grain's force is final (:func:`_grain_contacts`' ``finish``), so no sweep
    of its own; the call starts and ends with half kicks (synchronised velocities). A step that
    stops the run (an overlap, a non-finite force) has its next kick and drift taken back.
    Allocates nothing.
    """
    gravity, width, skin, capacity, tangential, rolling, local_damping, max_overlap_ratio = params
    motion_x, motion_y, base_x, base_fy, applied, fixed, active = frame
    fstats = scratch[3]
    pos, vel, omega, force, torque, radius, mass, inertia, mat = grains
    # Within the call the grains live in the packed rows and their forces in the accumulator
    # rows; the arrays are read here and written back at the end (and at an early return).
    A = scratch[0][0]
    S = scratch[1]
    pack_grains(grains, S)  # Python may have moved the grains since
    live = current_list(lists)
    chunk_reach(live[0], live[1], S.shape[0], scratch[2])  # Python may have changed the list since
    load_forces(force, torque, A)
    gx = 0.0
    ay = 0.0
    frame_work = 0.0
    if active:
        _fix_grains(S, fixed)
        # The frame's acceleration at t0 (a held one may have changed since the forces were made)
        gx = base_motion(motion_x[0], motion_x[1], motion_x[2], motion_x[3], t0, base_x)[2]
        ay = base_motion(motion_y[0], motion_y[1], motion_y[2], motion_y[3], t0, base_fy)[2]
        if gx != applied[0] or ay != applied[1]:
            _frame_kick(S, A, mass, gx - applied[0], ay - applied[1])
    max_ratio_seen = 0.0
    base_force_sum = 0.0
    base_work = 0.0
    contact_steps = 0.0
    rebuilds = 0
    half = 0.5 * dt
    steps_done = n_steps
    out_status[STATUS_CODE] = STATUS_OK
    for step in range(n_steps):
        t = t0 + step * dt
        if step == 0:
            disp2 = _kick_drift(S, A, half, dt, tangential, lists[5])
            if active:  # the pseudo-force's work over the drift, at the drift's velocities
                px, py = _momentum(S, mass)
                frame_work -= (gx * px + ay * py) * dt
        else:  # the force pass of the step before made this step's kick and drift, row by row
            disp2 = fstats[FORCE_DISP2]
        if disp2 > 0.25 * skin * skin:
            cnt = _rebuild(grains, S, tables, lists, width, skin, capacity)
            if cnt < 0:
                _undo_drift(S, A, dt, half, tangential)
                unpack_grains(S, grains)
                unpack_forces(A, force, torque)
                out_status[STATUS_CODE] = STATUS_NEIGHBOUR_OVERFLOW
                out_status[STATUS_STEPS] = step
                # The statistics of the steps done so far: the caller resumes and combines them.
                stats[STAT_MAX_OVERLAP] = max_ratio_seen
                stats[STAT_BASE_FORCE] = base_force_sum / max(step, 1)
                stats[STAT_CONTACTS] = -cnt
                stats[STAT_BASE_WORK] = base_work
                stats[STAT_CONTACT_STEPS] = contact_steps
                stats[STAT_REBUILDS] = rebuilds
                stats[STAT_FRAME_WORK] = frame_work
                applied[0] = gx
                applied[1] = ay
                return
            rebuilds += 1
            live = current_list(lists)
            chunk_reach(live[0], live[1], S.shape[0], scratch[2])
        base_y, v_half = _advance_base(motion, base, t, dt)
        kick = dt if step + 1 < n_steps else 0.0  # the last step's closing half kick is below
        if active:
            _advance_base(motion_x, base_x, t, dt)
            _advance_base(motion_y, base_fy, t, dt)
            gx = base_x[2]
            ay = base_fy[2]
        _force_pass(grains, tables, lists, wall, gx, gravity + ay, width, base_y, v_half, dt, tangential,
                    rolling, scratch, kick, local_damping, active != 0)  # fmt: skip
        if active and kick > 0.0:  # the pass summed the kicked rows' momentum as it went
            frame_work -= (gx * fstats[FORCE_MOMENTUM_X] + ay * fstats[FORCE_MOMENTUM_Y]) * dt
        base_force_sum += fstats[FORCE_BASE_FORCE]
        base_work += fstats[FORCE_BASE_FORCE] * v_half * dt  # the base pushes the grains up
        contact_steps += fstats[FORCE_CONTACTS]
        if fstats[FORCE_MAX_OVERLAP] > max_ratio_seen:
            max_ratio_seen = fstats[FORCE_MAX_OVERLAP]
        if fstats[FORCE_MAX_OVERLAP] > max_overlap_ratio or not math.isfinite(fstats[FORCE_BASE_FORCE]):
            finite = math.isfinite(fstats[FORCE_BASE_FORCE])
            out_status[STATUS_CODE] = STATUS_OVERLAP if finite else STATUS_NON_FINITE
            steps_done = step + 1
            if kick > 0.0:  # take back the next step's kick and drift, made with these forces
                _undo_drift(S, A, dt, kick, tangential)
            break
    _closing_kick(S, A, half, tangential)  # velocities at the step end, as the outputs expect
    unpack_grains(S, grains)
    unpack_forces(A, force, torque)
    out_status[STATUS_STEPS] = n_steps if out_status[STATUS_CODE] == STATUS_OK else steps_done
    ke, pe = _energies(grains, gravity)
    stats[STAT_MAX_OVERLAP] = max_ratio_seen
    stats[STAT_BASE_FORCE] = base_force_sum / max(steps_done, 1)
    stats[STAT_CONTACTS] = fstats[FORCE_CONTACTS]
    stats[STAT_REBUILDS] = rebuilds
    stats[STAT_BASE_WORK] = base_work
    stats[STAT_CONTACT_STEPS] = contact_steps
    stats[STAT_FRAME_WORK] = frame_work
    applied[0] = gx
    applied[1] = ay
    stats[STAT_KINETIC] = ke
    stats[STAT_GRAVITY] = pe
    live = current_list(lists)
    stats[STAT_SPRINGS] = spring_energy(S, mat, tables, live, wall[0], width, base[0], tangential, rolling)


# --- relaxation (settling) -------------------------------------------------------------------

# FIRE, the fast inertial relaxation engine (Bitzek et al., PRL 97, 170201, 2006) in its 2.0 form
# (Guenole et al., Comput. Mater. Sci. 175, 109584, 2020: semi-implicit Euler, half a step back at
# a reset), with their parameters. It relaxes a frictionless packing to rest far faster than
# damped dynamics, where the path does not matter: settling only.
FIRE_DELAY = 5  # steps with P = F.v > 0 before the step may grow
FIRE_INC = 1.1
FIRE_DEC = 0.5
FIRE_ALPHA_START = 0.1
FIRE_ALPHA_DEC = 0.99
# Slots of ``fire`` (FIRE_SLOTS,): the relaxation's state, carried from call to call.
FIRE_DT = 0  # the present step [s]
FIRE_ALPHA = 1  # the mixing coefficient
FIRE_POSITIVE = 2  # steps since the last reset
FIRE_TIME = 3  # sum of the steps taken [s] (a fictitious time)
FIRE_SLOTS = 4


@njit(cache=True, error_model="numpy")
def fire_steps(n_steps, grains, tables, lists, wall, base_y, params, fire, out_status, scratch):
    """``n_steps`` FIRE steps of a frictionless packing (no rotation) on a base at rest at
    ``base_y``. params : (gravity, width, skin, capacity, dt_max, dt_min, max_overlap_ratio);
    fire : (FIRE_SLOTS,) updated; out_status : (2,) [code, steps done]; the other bundles as in
    :func:`run_steps`. On a neighbour-buffer overflow the step's drift is taken back and the
    call returns (the caller grows the buffers and calls again). Allocates nothing."""
    gravity, width, skin, capacity, dt_max, dt_min, max_overlap_ratio = params
    pos, vel, omega, force, torque, radius, mass, inertia, mat = grains
    acc, S, cstats, fstats, threaded = scratch
    A = acc[0]
    n = pos.shape[0]
    pack_grains(grains, S)
    live = current_list(lists)
    chunk_reach(live[0], live[1], n, cstats)
    load_forces(force, torque, A)
    dt = fire[FIRE_DT]
    alpha = fire[FIRE_ALPHA]
    positive = fire[FIRE_POSITIVE]
    ref_pos = lists[5]
    out_status[STATUS_CODE] = STATUS_OK
    out_status[STATUS_STEPS] = n_steps
    for step in range(n_steps):
        power = 0.0
        ff = 0.0
        for i in range(n):
            power += A[i, 0] * S[i, 2] + A[i, 1] * S[i, 3]
            ff += A[i, 0] * A[i, 0] + A[i, 1] * A[i, 1]
        mixing = power > 0.0
        if mixing:
            positive += 1
            if positive > FIRE_DELAY:
                dt = min(dt * FIRE_INC, dt_max)
                alpha *= FIRE_ALPHA_DEC
        else:
            positive = 0
            dt = max(dt * FIRE_DEC, dt_min)
            alpha = FIRE_ALPHA_START
            for i in range(n):  # half a step back, and stop
                S[i, 0] -= 0.5 * dt * S[i, 2]
                S[i, 1] -= 0.5 * dt * S[i, 3]
                S[i, 2] = 0.0
                S[i, 3] = 0.0
        vv = 0.0
        for i in range(n):
            S[i, 2] += dt * A[i, 0] * S[i, 6]
            S[i, 3] += dt * A[i, 1] * S[i, 6]
            vv += S[i, 2] * S[i, 2] + S[i, 3] * S[i, 3]
        mix = alpha * math.sqrt(vv / ff) if mixing and ff > 0.0 else 0.0
        disp2 = 0.0
        for i in range(n):
            if mixing:
                S[i, 2] = (1.0 - alpha) * S[i, 2] + mix * A[i, 0]
                S[i, 3] = (1.0 - alpha) * S[i, 3] + mix * A[i, 1]
            S[i, 0] += dt * S[i, 2]
            S[i, 1] += dt * S[i, 3]
            ddx = S[i, 0] - ref_pos[i, 0]
            ddy = S[i, 1] - ref_pos[i, 1]
            disp2 = max(disp2, ddx * ddx + ddy * ddy)
        if disp2 > 0.25 * skin * skin:
            cnt = _rebuild(grains, S, tables, lists, width, skin, capacity)
            if cnt < 0:
                for i in range(n):
                    S[i, 0] -= dt * S[i, 2]
                    S[i, 1] -= dt * S[i, 3]
                out_status[STATUS_CODE] = STATUS_NEIGHBOUR_OVERFLOW
                out_status[STATUS_STEPS] = step
                fstats[FORCE_CONTACTS] = -cnt
                break
            live = current_list(lists)
            chunk_reach(live[0], live[1], n, cstats)
        fire[FIRE_TIME] += dt
        _force_pass(grains, tables, lists, wall, 0.0, gravity, width, base_y, 0.0, dt, False, False, scratch,
                    0.0, 0.0)  # fmt: skip
        if fstats[FORCE_MAX_OVERLAP] > max_overlap_ratio or not math.isfinite(fstats[FORCE_BASE_FORCE]):
            finite = math.isfinite(fstats[FORCE_BASE_FORCE])
            out_status[STATUS_CODE] = STATUS_OVERLAP if finite else STATUS_NON_FINITE
            out_status[STATUS_STEPS] = step + 1
            break
    fire[FIRE_DT] = dt
    fire[FIRE_ALPHA] = alpha
    fire[FIRE_POSITIVE] = positive
    unpack_grains(S, grains)
    unpack_forces(A, force, torque)


@njit(cache=True, error_model="numpy")
def group_means(vel, pos, group, inv_count, out_v, out_y):
    """Mean vertical velocity ``out_v`` and mean height ``out_y`` of each grain group
    (group[i] = -1: in none; ``inv_count``: 1 / the group's grain count). One pass over the
    grains, nothing allocated: it runs after every communication step."""
    for g in range(out_v.size):
        out_v[g] = 0.0
        out_y[g] = 0.0
    for i in range(vel.shape[0]):
        g = group[i]
        if g >= 0:
            out_v[g] += vel[i, 1]
            out_y[g] += pos[i, 1]
    for g in range(out_v.size):
        out_v[g] *= inv_count[g]
        out_y[g] *= inv_count[g]


@njit(cache=True, error_model="numpy")
def group_means_x(vel, pos, group, inv_count, out_v, out_x):
    """As :func:`group_means` for the horizontal: each group's mean x velocity ``out_v`` and
    mean x position ``out_x`` (unwrapped: x is never folded into the cell)."""
    for g in range(out_v.size):
        out_v[g] = 0.0
        out_x[g] = 0.0
    for i in range(vel.shape[0]):
        g = group[i]
        if g >= 0:
            out_v[g] += vel[i, 0]
            out_x[g] += pos[i, 0]
    for g in range(out_v.size):
        out_v[g] *= inv_count[g]
        out_x[g] *= inv_count[g]
