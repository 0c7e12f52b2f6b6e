"""DEM contact law and neighbour search against independent references."""

import math

import numpy as np
import pytest
import scipy.optimize

from soil_fmu import kernels as K
from soil_fmu.system import restitution_to_beta

from .dem_helpers import layer, system

R = 0.01
RHO = 2600.0
M = 4.0 / 3.0 * math.pi * R**3 * RHO
KN = 1.2e6


def collide(e, v0=0.5, dt_frac=0.002):
    """Head-on collision of two equal grains; returns (restitution, contact time, max |F1+F2|)."""
    sys_ = system([[0.3, 0.5], [0.3 + 2 * R + 1e-5, 0.5]], [R, R], lay=layer(restitution=e))
    sys_.vel[0] = (0.0, 0.0)
    sys_.vel[1] = (0.0, 0.0)
    sys_.vel[:, 0] = (v0 / 2, -v0 / 2)
    meff = M / 2
    dt = dt_frac * 2 * math.pi * math.sqrt(meff / KN)
    sys_.compute_forces(dt)
    t, t_in, t_out = 0.0, None, None
    newton = 0.0
    base_hist = np.zeros(2)
    for _ in range(200000):
        sys_.run(1, t, dt, K.MOTION_CONSTANT_ACCELERATION)
        t += dt
        f = sys_.force
        newton = max(newton, abs(f[0, 0] + f[1, 0]))
        gap = sys_.pos[1, 0] - sys_.pos[0, 0] - 2 * R
        if gap < 0 and t_in is None:
            t_in = t
        if t_in is not None and t_out is None and np.all(f == 0.0):
            t_out = t
        if t_out is not None and gap > 1e-5:
            break
    del base_hist
    rel_v = sys_.vel[1, 0] - sys_.vel[0, 0]
    return rel_v / v0, t_out - t_in, newton


def clipped_restitution(e):
    """Independent: closed-form damped overlap d(t) = v0/wd exp(-z w0 t) sin(wd t) until the
    force k d + c d' first reaches 0 (the clip); the grains then leave with d'(t*)."""
    meff = M / 2
    w0 = math.sqrt(KN / meff)
    z = restitution_to_beta(e)
    wd = w0 * math.sqrt(1 - z * z)
    c = 2 * z * math.sqrt(KN * meff)

    def d(t):
        return math.exp(-z * w0 * t) * math.sin(wd * t) / wd

    def dd(t):
        return math.exp(-z * w0 * t) * (math.cos(wd * t) - z * w0 / wd * math.sin(wd * t))

    t_star = scipy.optimize.brentq(lambda t: KN * d(t) + c * dd(t), 0.5 * math.pi / wd, math.pi / wd)
    return -dd(t_star), t_star


def test_elastic_collision_restitution_and_duration():
    e_meas, t_c, _ = collide(1.0)
    # Undamped: e = 1 and contact time pi sqrt(m_eff / k_n); Verlet errors are O(dt^2),
    # dt = T/500 here, plus one step of timing resolution.
    assert e_meas == pytest.approx(1.0, abs=1e-4)
    dt = 0.002 * 2 * math.pi * math.sqrt(M / 2 / KN)
    assert t_c == pytest.approx(math.pi * math.sqrt(M / 2 / KN), abs=1.5 * dt)


@pytest.mark.parametrize("e", [0.3, 0.5, 0.9])
def test_damped_collision_with_clipped_force(e):
    # We clip the normal force at zero (no attraction): the measured restitution is then
    # slightly above e_n; compare with the closed-form clipped value, not e_n itself.
    # The error is first order in dt (the dashpot sees the half-step velocity and the clip
    # is resolved to one step): for e = 0.3 it measured -9e-3, -2.9e-3, +2.6e-4 at
    # dt = T/250, T/500, T/1000. At T/1000 we ask for 1e-3, and for convergence.
    e_meas, t_c, newton = collide(e, dt_frac=0.001)
    e_coarse = collide(e, dt_frac=0.004)[0]
    e_ref, t_ref = clipped_restitution(e)
    assert e_ref > e  # the clip always gives back some energy
    assert e_meas == pytest.approx(e_ref, rel=1e-3)
    assert abs(e_meas - e_ref) < abs(e_coarse - e_ref)
    dt = 0.001 * 2 * math.pi * math.sqrt(M / 2 / KN)
    assert t_c == pytest.approx(t_ref, abs=1.5 * dt)
    # Newton's third law, to round-off of the force magnitude.
    assert newton <= 1e-12 * KN * R


def test_repulsion_sign_pushes_overlapping_grains_apart():
    sys_ = system([[0.3, 0.5], [0.3 + 1.9 * R, 0.5]], [R, R])
    sys_.compute_forces(1e-6)
    assert sys_.force[0, 0] < 0 < sys_.force[1, 0]
    assert sys_.force[1, 0] == pytest.approx(KN * 0.1 * R, rel=1e-12)


@pytest.mark.parametrize("stretch_over_cap", [0.5, -0.5, 1.0, 2.0, -3.0])
def test_coulomb_cap_on_a_pressed_pair(stretch_over_cap):
    """Two grains pressed side by side at rest (fn = k_n delta, no dashpot), the tangential
    spring preset to a stretch: below the cap the force is k_s s and the spring keeps its
    stretch; above it the force is mu fn with the spring's sign and the stretch is set back to
    mu fn / k_s (the kernel clamps the stretch, not the force: both closed forms checked)."""
    mu, ks, delta = 0.4, 9.6e5, 0.05 * R
    sys_ = system([[0.3, 0.5], [0.3 + 2 * R - delta, 0.5]], [R, R], lay=layer(friction=mu, k_s=ks))
    fn = KN * delta
    s0 = stretch_over_cap * mu * fn / ks
    start, nbj, hist = sys_.live()
    assert start[-1] == 1 and nbj[0] == 1  # the one pair, i = 0, j = 1
    hist[0, 0] = s0
    sys_.compute_forces(1e-6)
    ft = ks * s0 if abs(stretch_over_cap) <= 1.0 else math.copysign(mu * fn, s0)
    # n = +x from grain 0 to 1, t = (-n_y, n_x) = +y: grain 0 gets (-fn, +ft), grain 1 the opposite.
    assert sys_.force[0, 0] == pytest.approx(-fn, rel=1e-12)
    assert sys_.force[0, 1] == pytest.approx(ft, rel=1e-12)
    assert sys_.force[1] == pytest.approx(-sys_.force[0], rel=1e-12)
    assert sys_.torque[0] == pytest.approx(R * ft, rel=1e-12)
    assert sys_.torque[1] == pytest.approx(R * ft, rel=1e-12)
    assert sys_.live()[2][0, 0] == pytest.approx(ft / ks, rel=1e-12)


def random_packing(n, width, rng, height=0.3):
    r = rng.uniform(0.8 * R, 1.2 * R, n)
    pos = np.column_stack([rng.uniform(0, width, n), rng.uniform(0.05, 0.05 + height, n)])
    return pos, r


def brute_force_forces(sys_, dt):
    """All pairs j > i in the neighbour arrays: an O(N^2) list, no cells."""
    n = sys_.n
    start = np.zeros(n + 1, np.int64)
    js = []
    for i in range(n):
        start[i] = len(js)
        js.extend(range(i + 1, n))
    start[n] = len(js)
    nbj = np.array(js, np.int64)
    hist = np.zeros((nbj.size, 2))
    coef = np.zeros((nbj.size, K.PAIR_COLUMNS))
    K.pair_coefficients(start, nbj, sys_.mass, sys_.mat, sys_.tables(), coef)
    force, torque, stats = np.zeros((n, 2)), np.zeros(n), np.zeros(K.N_FORCE_STATS)
    grains = (sys_.pos, sys_.vel, sys_.omega, force, torque, sys_.radius, sys_.mass, sys_.inertia, sys_.mat)
    K.compute_forces(
        grains, sys_.tables(), (start, nbj, hist, coef), (np.zeros((n, 2)), sys_.wall_cn), sys_.gravity,
        sys_.width, 0.0, 0.0, dt, sys_.tangential, sys_.rolling, stats, 1, np.zeros((n, K.PACK_COLUMNS)),
        np.zeros((1, n, K.ACC_COLUMNS)),
    )  # fmt: skip
    return force, torque


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_neighbour_list_forces_equal_brute_force_across_the_seam(seed):
    rng = np.random.default_rng(seed)
    width = 0.2
    pos, r = random_packing(400, width, rng)
    pos[:40, 0] = rng.uniform(-0.01, 0.01, 40) % width  # crowd the periodic seam
    sys_ = system(pos, r, lay=layer(friction=0.5), width=width, gravity=9.81)
    sys_.vel[:] = rng.normal(0, 0.1, (400, 2))
    sys_.omega[:] = rng.normal(0, 5.0, 400)
    stats = sys_.compute_forces(1e-6)
    assert stats[K.FORCE_CONTACTS] > 200  # many contacts, some across the seam
    f_ref, t_ref = brute_force_forces(sys_, 1e-6)
    scale = KN * R
    np.testing.assert_allclose(sys_.force, f_ref, rtol=0, atol=1e-11 * scale)
    np.testing.assert_allclose(sys_.torque, t_ref, rtol=0, atol=1e-11 * scale * R)


def test_narrow_column_finds_pairs_through_the_seam():
    # Width of 4.2 radii: one cell across; a pair straddling x = 0 must be found.
    width = 4.2 * R
    sys_ = system([[0.1 * R, 0.5], [width - 1.8 * R, 0.5]], [R, R], width=width)
    sys_.compute_forces(1e-6)
    assert sys_.force[0, 0] > 0.0  # pushed to +x by its image neighbour at -1.9 R


def test_threaded_force_pass_equals_serial_to_round_off():
    rng = np.random.default_rng(7)
    width = 0.3
    pos, r = random_packing(600, width, rng)
    sys_ = system(pos, r, lay=layer(friction=0.5), width=width, gravity=9.81)
    sys_.vel[:] = rng.normal(0, 0.1, (600, 2))
    serial = sys_.compute_forces(1e-6).copy()
    f1, t1 = sys_.force.copy(), sys_.torque.copy()
    start, nbj, hist = sys_.live()
    hist[:] = 0.0
    sys_.wall_hist[:] = 0.0
    acc, packed = np.zeros((3, 600, K.ACC_COLUMNS)), np.zeros((600, K.PACK_COLUMNS))
    buffers = acc, packed, np.zeros((3, K.N_FORCE_STATS))
    stats = np.zeros(K.N_FORCE_STATS)
    K.compute_forces_parallel(
        sys_.grains(), sys_.tables(), sys_.pairs(), sys_.wall(), sys_.gravity, width, 0.0, 0.0, 1e-6, True,
        False, stats, buffers,
    )  # fmt: skip
    # Same terms, summed per chunk then across chunks: equal to round-off of the largest force.
    np.testing.assert_allclose(sys_.force, f1, rtol=0, atol=1e-12 * KN * R)
    np.testing.assert_allclose(sys_.torque, t1, rtol=0, atol=1e-12 * KN * R * R)
    np.testing.assert_allclose(stats, serial, rtol=1e-12)


def springs_by_hand(sys_):
    """0.5 kn d^2 + 0.5 ks s^2 (+ 0.5 ks r_eff^2 th^2) over the pairs in touch (two grains of
    material 0, no periodic image) and the grains on the base, from the positions and springs."""
    (x0, y0), (x1, y1) = sys_.pos
    r0, r1 = sys_.radius
    hist = sys_.nb_hist[int(sys_.current[0])]
    kn, ks, kw, ksw = sys_.kn[0, 0], sys_.ks[0, 0], sys_.kn[0, 1], sys_.ks[0, 1]
    e = 0.0
    d = r0 + r1 - math.hypot(x1 - x0, y1 - y0)
    if d > 0:
        reff = r0 * r1 / (r0 + r1)
        e += 0.5 * kn * d**2 + 0.5 * ks * hist[0, 0] ** 2 + 0.5 * ks * reff**2 * hist[0, 1] ** 2
    for g in range(2):
        d = sys_.radius[g] - (sys_.pos[g, 1] - sys_.base[0])
        if d > 0:
            e += 0.5 * kw * d**2 + 0.5 * ksw * sys_.wall_hist[g, 0] ** 2
            e += 0.5 * ksw * sys_.radius[g] ** 2 * sys_.wall_hist[g, 1] ** 2
    return e


@pytest.mark.parametrize("rolling", [False, True])
def test_spring_energy_closed_form(rolling):
    """The springs' energy (summed once per kernel call, not by the force pass) against its
    closed form for one pair and two grains on the base: 0.5 kn d^2 + 0.5 ks s^2 (+ 0.5 kr th^2,
    kr = ks r_eff^2), with the springs the force pass left, after one pass and at the end of a
    run (run_steps' own figure)."""
    lay = layer(friction=0.5, rolling_friction=0.1) if rolling else layer(friction=0.5)
    d, d_base = 2e-5, 1e-5
    sys_ = system([[0.3, R - d_base], [0.3 + 2 * R - d, R - d_base]], [R, R], lay=lay, rolling=rolling)
    sys_.omega[:] = (3.0, -1.0)
    dt = 1e-6
    stats = sys_.compute_forces(dt)  # one pass: springs s = v_t dt from zero
    hist = sys_.nb_hist[int(sys_.current[0])]
    assert hist[0, 0] != 0.0 and np.all(sys_.wall_hist[:, 0] != 0.0)
    assert (hist[0, 1] != 0.0) == rolling
    expect = springs_by_hand(sys_)
    assert expect > 0.5 * sys_.kn[0, 0] * d**2  # the tangential springs count
    assert stats[K.FORCE_SPRINGS] == pytest.approx(expect, rel=1e-12)
    sys_.run(50, 0.0, dt, K.MOTION_CONSTANT_ACCELERATION, check_energy=False)
    assert sys_.stats[K.STAT_SPRINGS] == pytest.approx(springs_by_hand(sys_), rel=1e-12)
