"""The settled deposit measured (soil_fmu.measure) against exact answers: a hexagonal crystal
of equal disks, the weight of a settled column, the rattler rule, clipped disk areas."""

import math

import numpy as np
import pytest

from soil_fmu.measure import clipped_area, measure_deposit, packing_fraction, rattlers
from soil_fmu.model import SoilModel
from tests.deposits import small_config
from tests.unit.dem_helpers import layer, system

R = 0.01


def crystal(n_x=16, n_rows=40, squeeze=1e-6, gravity=0.0):
    """A hexagonal packing of equal disks, rows of n_x, in a periodic column n_x a wide, the
    bottom row touching the base; neighbours a = 2 R (1 - squeeze) apart (all six in contact)."""
    a = 2 * R * (1 - squeeze)
    p = a * math.sqrt(3) / 2  # row period
    pos = [
        ((k + 0.5 * (row % 2)) * a, R * (1 - squeeze) + row * p) for row in range(n_rows) for k in range(n_x)
    ]
    s = system(np.array(pos), np.full(len(pos), R), width=n_x * a, gravity=gravity, lay=layer(friction=0.5))
    return s, a, p


def test_a_hexagonal_crystal_has_its_exact_packing_fraction_and_coordination_six():
    s, a, p = crystal()
    margin = 3 * 2 * R
    rows = 20  # a window of whole row periods: exact for the periodic density, whatever its offset
    surface = 2 * margin + rows * p
    state = measure_deposit(s, 1, surface, thickness_m=2 * R)
    exact = math.pi * R**2 / (a * p)  # one disk per a x p cell; pi / (2 sqrt 3) when touching
    assert state["packing_fraction"] == pytest.approx(exact, rel=1e-12)
    assert exact == pytest.approx(math.pi / (2 * math.sqrt(3)), rel=1e-5)
    assert state["void_ratio"] == pytest.approx((1 - exact) / exact, rel=1e-12)
    assert state["coordination_number"] == 6.0 and state["mechanical_coordination_number"] == 6.0
    assert state["rattler_fraction"] == 0.0


def test_the_stress_of_a_settled_column_balances_its_weight():
    model = SoilModel(small_config())
    dep = model.config.deposit
    state = measure_deposit(model.system, len(dep.layers), model.surface_height_m, 2 * dep.mean_radius_m)
    assert state["stress_over_overburden"] == pytest.approx(1.0, abs=0.02)
    prof = state["stress_profile"]
    lo, hi = state["window_m"]
    for y0, y1, sv, ov in zip(
        prof["slab_bottom_m"], prof["slab_top_m"], prof["sigma_v_kpa"], prof["overburden_kpa"], strict=True
    ):
        if y0 >= lo and y1 <= hi:
            assert sv == pytest.approx(ov, rel=0.03), (y0, sv, ov)
    # A real granular state, not a crystal: looser, fewer contacts, some lateral confinement.
    assert 0.75 < state["packing_fraction"] < 0.9 and 3.0 < state["coordination_number"] < 5.5
    assert 0.1 < state["k0"] < 2.0
    assert [row["layer"] for row in state["layers"]] == [1, 2]
    assert state["layers"][0]["settled_top_m"] < state["layers"][1]["settled_top_m"]


def test_rattlers_are_removed_until_every_grain_left_has_two_contacts():
    # A chain 0-1-2-3 with 0 on the base: 3 has one contact -> rattler; then 2 has one -> rattler;
    # 1 keeps 0 only -> rattler; 0 keeps the base only -> rattler. A triangle 4-5-6 stays.
    i = np.array([0, 1, 2, 4, 5, 4])
    j = np.array([1, 2, 3, 5, 6, 6])
    wall = np.array([1, 0, 0, 0, 0, 0, 0])
    assert rattlers(7, i, j, wall).tolist() == [True] * 4 + [False] * 3
    wall2 = np.array([1, 0, 0, 1, 0, 0, 0])  # 3 on the base too: the chain carries load
    assert not rattlers(7, i, j, wall2)[:4].any()


def test_clipped_disk_areas():
    y, r = np.array([0.0, 0.0, 5.0]), np.array([1.0, 1.0, 1.0])
    assert clipped_area(y[:1], r[:1], -2, 2)[0] == pytest.approx(math.pi)
    assert clipped_area(y[:1], r[:1], 0, 2)[0] == pytest.approx(math.pi / 2)
    h = 0.5  # a circular segment of height 0.5: r^2 acos(1 - h) - (1 - h) sqrt(2 h - h^2)
    seg = math.acos(1 - h) - (1 - h) * math.sqrt(2 * h - h * h)
    assert clipped_area(y[:1], r[:1], 0.5, 3)[0] == pytest.approx(seg)
    assert packing_fraction(y, r, 4.0, -1, 1) == pytest.approx(2 * math.pi / 8)
