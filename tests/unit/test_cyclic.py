"""Stress-strain loops from a column's records, against the closed-form viscoelastic column.

A uniform column on a rigid base, complex modulus G* = G (1 + 2 i D), shaken harmonically at
the base: u(z) = U cos(k (H - z)) / cos(k H), k = w / sqrt(G* / rho). Its accelerations and
displacements at the measuring points are what a run records; the loops read from them give G
and D back (the loop's D = sin(delta) / 2 with tan(delta) = 2 D)."""

import math

import numpy as np
import pytest

from master.analysis.cyclic import stress_strain


def column_records(g, d, rho=1500.0, h=0.4, f=20.0, u_base=1e-5, n_points=41, cycles=6):
    w = 2 * math.pi * f
    k = w / np.sqrt(g * (1 + 2j * d) / rho)
    z = np.linspace(0.0, h, n_points)
    t = np.arange(0.0, cycles / f, 1e-4) + 1e-4
    shape = u_base * np.cos(k * (h - z)) / np.cos(k * h)
    u = np.real(shape[:, None] * np.exp(1j * w * t)[None, :])
    a = -(w**2) * u
    return t, z, a, u


@pytest.mark.parametrize("d", [0.01, 0.05])
def test_the_loops_give_the_columns_modulus_and_damping_back(d):
    g = 2.5e7
    t, z, a, u = column_records(g, d)
    out = stress_strain(t, z, a, u, 0.4, 1500.0, 20.0, t_from_s=0.0, k0=0.5)
    assert out["cycles"] == 6
    for iv in out["intervals"][:-3]:  # (the top ones: strain tends to zero, its ratio to noise)
        assert iv["secant_shear_modulus_pa"] == pytest.approx(g * math.sqrt(1 + 4 * d**2), rel=0.01)
        assert iv["damping_ratio"] == pytest.approx(d / math.sqrt(1 + 4 * d**2), rel=0.02)
        assert iv["phase_lag_deg"] == pytest.approx(math.degrees(math.atan(2 * d)), rel=0.02)  # stress leads
        assert iv["mean_effective_stress_pa"] == pytest.approx(1500.0 * 9.81 * (0.4 - iv["mid_m"]) * 2 / 3)


def test_the_strain_amplitude_is_the_intervals_own():
    t, z, a, u = column_records(2.5e7, 0.02, u_base=3e-5, n_points=5)
    out = stress_strain(t, z, a, u, 0.4, 1500.0, 20.0, t_from_s=0.0)
    first = out["intervals"][0]
    du = u[1] - u[0]
    assert first["shear_strain_amplitude"] == pytest.approx(0.5 * (du.max() - du.min()) / z[1], rel=1e-3)
    assert out["intervals"][0]["shear_strain_amplitude"] > out["intervals"][-1]["shear_strain_amplitude"]


def test_too_few_cycles_give_nothing():
    t, z, a, u = column_records(2.5e7, 0.02, cycles=3)
    assert stress_strain(t, z, a, u, 0.4, 1500.0, 20.0, t_from_s=0.11) is None


def test_five_points_as_a_four_layer_run_records_them_keep_the_damping():
    """The stress between sparse points is integrated from a linear acceleration profile: its
    magnitude errs with the spacing, its phase (the damping) barely."""
    t, z, a, u = column_records(2.5e7, 0.01, n_points=5)
    out = stress_strain(t, z, a, u, 0.4, 1500.0, 20.0, t_from_s=0.0)
    for iv in out["intervals"][:2]:
        assert iv["damping_ratio"] == pytest.approx(0.01, rel=0.1)
        assert iv["secant_shear_modulus_pa"] == pytest.approx(2.5e7, rel=0.05)


def test_step_mean_accelerations_are_read_at_their_own_instants():
    """The soil FMU's accelerations are step means: h / 2 late. Uncorrected they read as a
    negative damping of about w h / 4; corrected, the column's own."""
    t, z, a, u = column_records(2.5e7, 0.01, n_points=41)
    h = 5e-4
    w = 2 * math.pi * 20.0
    # the mean over [t - h, t] of a harmonic: its value at t - h/2 times sinc(w h / 2)
    t_shift = np.interp(t - 0.5 * h, t, np.arange(t.size))
    a_mean = (
        np.array([np.interp(t_shift, np.arange(t.size), row) for row in a])
        * math.sin(w * h / 2)
        / (w * h / 2)
    )
    plain = stress_strain(t[10:], z, a_mean[:, 10:], u[:, 10:], 0.4, 1500.0, 20.0, t_from_s=0.0)
    fixed = stress_strain(t[10:], z, a_mean[:, 10:], u[:, 10:], 0.4, 1500.0, 20.0, t_from_s=0.0,
                          acceleration_lag_s=0.5 * h)  # fmt: skip
    assert plain["intervals"][0]["damping_ratio"] == pytest.approx(0.01 - w * h / 4, abs=1e-3)
    assert fixed["intervals"][0]["damping_ratio"] == pytest.approx(0.01, rel=0.03)
