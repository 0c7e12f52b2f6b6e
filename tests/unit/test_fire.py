"""FIRE relaxation (soil_fmu.kernels.fire_steps), which ends a frictionless settling: it reaches the
static equilibrium, checked against the closed form of a stack of grains, and a settling that
uses it is a deposit at rest."""

from dataclasses import replace

import numpy as np
import pytest

from soil_fmu import kernels as K
from soil_fmu import packing
from tests.deposits import small_deposit
from tests.unit.dem_helpers import system

R = 0.01
KN = 1.2e6
G = 9.81


def stack(n, gap):
    """``n`` equal grains in a vertical line, ``gap`` [m] apart, in a column one grain wide."""
    y = R + np.arange(n) * (2 * R + gap) + gap
    return system(np.column_stack([np.full(n, 0.5 * R), y]), np.full(n, R), width=2.2 * R, gravity=G)


def relax_to_rest(s, steps=400, rounds=50):
    dt = 0.05 * packing.contact_period(s.mass, s.kn)
    fire = s.new_fire_state(dt)
    for _ in range(rounds):
        s.relax(steps, fire, dt_max=2.0 * dt, dt_min=0.02 * dt)
        if packing.residual_force(s, G) < 1e-9:
            break
    return fire


def test_a_stack_relaxes_to_the_closed_form_overlaps():
    # Grain k (0 at the base) carries the weight of the n - k grains from it up: the base contact
    # overlaps n m g / kn_wall, contact k-(k+1) (n - k - 1) m g / kn (the tables give 2 k_n in
    # series with 2 k_n: k_n between grains and against the base alike).
    n = 6
    s = stack(n, gap=0.2 * R)
    fire = relax_to_rest(s)
    m = s.mass[0]
    y = s.pos[:, 1]
    base_overlap = R - y[0]
    overlaps = 2 * R - np.diff(y)
    kn = s.kn[0, 0]
    kn_wall = s.kn[0, 1]
    assert base_overlap == pytest.approx(n * m * G / kn_wall, rel=1e-6)
    np.testing.assert_allclose(overlaps, (n - 1 - np.arange(n - 1)) * m * G / kn, rtol=1e-6)
    assert packing.residual_force(s, G) < 1e-9
    assert np.all(s.vel[:, 0] == 0.0)  # nothing pushes a perfect stack sideways
    assert fire[K.FIRE_TIME] > 0.0


def test_relaxation_refuses_a_frictional_system():
    s = system([[0.0, R]], [R], lay=None, gravity=G, tangential=True)
    with pytest.raises(Exception, match="frictionless"):
        s.relax(10, s.new_fire_state(1e-6), 2e-6, 1e-8)


def test_a_frictionless_settling_ends_in_fire_at_rest_and_is_reproducible():
    dep = replace(small_deposit(), seed=3)
    a = packing.settle(dep)
    b = packing.settle(dep)
    np.testing.assert_array_equal(a.pos, b.pos)  # the same parameters give the same deposit
    assert 0.0 < a.settle_fire_time_s < a.settle_time_s  # collapsed by dynamics, then relaxed
    assert packing.residual_force(a, dep.gravity_m_s2) < packing.FIRE_RESIDUAL
    held = a.new_state()
    at_rest, moved = packing.release_check(a, 0.0, 0.05 * packing.contact_period(a.mass, a.kn), held)
    assert at_rest and moved < packing.RELEASE_MAX_MOVE * float(np.mean(a.radius))
