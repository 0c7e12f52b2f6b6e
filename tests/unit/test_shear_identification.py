"""The SH column's identification: v_s from a static shear test (gravity tilted), checked on
synthetic profiles and on a lattice with a closed form; the three velocities compared; a
horizontal test's record in shear-wave words.

A triangular lattice of equal disks a apart with normal springs k is isotropic with
mu = (sqrt 3 / 4) k per unit thickness and mass m per sqrt(3)/2 a^2, so v_s^2 = 3 k a^2 / (8 m)
(v_s / v_p = 1 / sqrt 3). On a fixed bottom row, under a horizontal body force m a per grain,
row j's pull on row j - 1 is (rows above) x m a through two springs at 60 degrees (k / 2 per
grain horizontally, no vertical part), which is the continuum's u(z) = (a / v_s^2)(H z - z^2/2)
at the rows, H half a row above the top row's centre."""

import math

import numpy as np
import pytest
from scipy.sparse.linalg import spsolve

from master.analysis.column import static_shear
from master.studies.deposit import as_shear, p_beside_s, three_ways
from tests.unit.dem_helpers import layer, system

K_N = 1.2e6
R = 0.01


def test_a_uniform_columns_profile_gives_its_velocity_exactly():
    v_s, a, h = 140.0, 0.2, 0.5
    z = np.array([0.1, 0.2, 0.3, 0.45])
    u = a / v_s**2 * (h * z - 0.5 * z**2)
    out = static_shear(z, u, a, h)
    assert out["v_s_m_s"] == pytest.approx(v_s, rel=1e-12)
    assert out["shape_misfit"] == pytest.approx(0.0, abs=1e-12)
    assert [p["v_s_m_s"] for p in out["points"]] == pytest.approx([v_s] * 4, rel=1e-12)


def test_a_stiffer_base_bends_the_profile_and_is_said_so():
    """v_s^2 growing with depth (confinement): u(z) = a int_0^z (H - s) / v_s(s)^2 ds."""
    from scipy.integrate import quad

    a, h, v0 = 1.0, 0.5, 100.0

    def v2(zeta):
        return v0**2 * (1.0 + 2.0 * (h - zeta) / h)  # three times stiffer at the base

    z = np.linspace(0.05, 0.5, 6)
    u = np.array([quad(lambda q: a * (h - q) / v2(q), 0.0, zk)[0] for zk in z])
    bent = static_shear(z, u, a, h)
    assert bent["shape_misfit"] > 0.03
    point_v = [pt["v_s_m_s"] for pt in bent["points"]]
    assert point_v == sorted(point_v, reverse=True)  # each point's column below it: softer going up
    assert v0 < bent["v_s_m_s"] < math.sqrt(3.0) * v0


def test_the_lattice_column_under_tilted_gravity_shears_as_its_continuum():
    a = 2 * R * (1 - 1e-6)
    p = a * math.sqrt(3) / 2
    n_x, n_rows = 16, 30
    pos = [((k + 0.5 * (r % 2)) * a, R + r * p) for r in range(n_rows) for k in range(n_x)]
    s = system(np.array(pos), np.full(len(pos), R), width=n_x * a,
               lay=layer(radius_min_m=R, radius_max_m=R, k_n=K_N, friction=0.0))  # fmt: skip
    k, _ = s.stiffness_operator()
    row = np.repeat(np.arange(n_rows), n_x)
    free = np.flatnonzero(row > 0)  # the bottom row fixed to the base (a rough base)
    dofs = np.sort(np.concatenate([3 * free, 3 * free + 1]))  # frictionless: no spin stiffness
    accel = 0.3  # m/s2 horizontally, gravity tilted by about 1.75 degrees
    f = np.zeros(3 * s.n)
    f[3 * free] = s.mass[free] * accel
    u = np.zeros(3 * s.n)
    u[dofs] = spsolve(k.tocsr()[dofs][:, dofs].tocsc(), f[dofs])
    z = np.arange(1, n_rows) * p
    ux = np.array([u[3 * np.flatnonzero(row == j)].mean() for j in range(1, n_rows)])
    out = static_shear(z, ux, accel, (n_rows - 1) * p + 0.5 * p)
    v_s = math.sqrt(3 * K_N * a**2 / (8 * s.mass[0]))
    assert out["v_s_m_s"] == pytest.approx(v_s, rel=1e-6)
    assert out["shape_misfit"] < 1e-6


def test_three_ways_agree_or_say_why_not():
    ok = three_ways(130.0, 125.0, 133.0, 1500.0)
    assert ok["within_10_percent"] and "note" not in ok
    assert ok["shear_modulus_pa"]["from_4Hf1"] == pytest.approx(1500.0 * 130.0**2)
    slow_pulse = three_ways(133.3, 121.6, 135.2, 1500.0, pulse_wavelength_diameters=5.1)
    assert not slow_pulse["within_10_percent"]
    assert slow_pulse["spread"] == pytest.approx(135.2 / 121.6 - 1)
    assert "5.1 grain diameters long, travels slower" in slow_pulse["note"]
    apart = three_ways(100.0, 90.0, 140.0, 1500.0)  # the long waves disagree: no reason offered
    assert not apart["within_10_percent"] and "note" not in apart


def test_poisson_ratio_of_the_velocity_ratio():
    out = p_beside_s({"v_p_from_4Hf1_m_s": math.sqrt(3) * 100.0, "f1_hz": 50.0}, 100.0)
    assert out["v_s_over_v_p"] == pytest.approx(1 / math.sqrt(3))
    assert out["poisson_ratio_isotropic"] == pytest.approx(0.25)  # the lattice's 1/4


def test_a_horizontal_record_speaks_of_v_s_and_g_but_keeps_the_vertical_beside_it():
    record = {
        "pulse": {"v_p_m_s": 120.0, "constrained_modulus_pa": 2e7},
        "identification": {"note": "v_p = 4 H f1"},
        "p_waves": {"v_p_from_4Hf1_m_s": 190.0},
    }
    out = as_shear(record)
    assert out["pulse"] == {"v_s_m_s": 120.0, "shear_modulus_pa": 2e7}
    assert out["identification"]["note"] == "v_s = 4 H f1"
    assert out["p_waves"] == {"v_p_from_4Hf1_m_s": 190.0}


def test_each_intervals_velocity_is_its_own():
    """Two layers, v_s 80 over 160 m/s: the interval velocities from the strains find each."""
    a, h, z_i = 0.5, 0.4, 0.2

    def u_of(z):  # integral of a (h - s) / v(s)^2 from 0 to z
        lo = min(z, z_i)
        u = a * (h * lo - 0.5 * lo**2) / 160.0**2
        if z > z_i:
            u += a * ((h * z - 0.5 * z**2) - (h * z_i - 0.5 * z_i**2)) / 80.0**2
        return u

    z = np.array([0.1, 0.2, 0.3, 0.4])
    out = static_shear(z, [u_of(x) for x in z], a, h)
    assert [iv["v_s_m_s"] for iv in out["intervals"]] == pytest.approx([160.0, 160.0, 80.0, 80.0], rel=1e-9)
