"""A grain-count refinement that keeps the sand fixed (``stiffness_reference_radius_m``),
checked against the exact continuum of a hexagonal crystal.

A triangular lattice of equal disks a apart with normal springs k has the constrained modulus
C22 = (3 sqrt 3 / 4) k (per unit thickness) and the mass per area m / (sqrt 3 / 2 a^2), so
v_p^2 = 9 k a^2 / (8 m). Under sphere mass (m ~ r^3) at a fixed k, halving the grains makes
v_p grow by sqrt 2; with k ~ r it stays. The column's first vertical mode is read from the
linearised contact network (GrainSystem.stiffness_operator) by the Rayleigh quotient of the
continuum's quarter-sine, an upper bound that is exact for the continuum."""

import math

import numpy as np
import pytest

from sandframe_common.errors import ConfigError
from soil_fmu.config import SoilConfig, grain_mean_radius_m
from tests.unit.dem_helpers import layer, system

K_N = 1.2e6
WIDTH = 0.32
R = 0.01


def crystal_f1_hz(radius, k_n, n_rows):
    """(Rayleigh f1 of the crystal column's vertical quarter-sine [Hz], continuum f1 [Hz])."""
    a = 2 * radius * (1 - 1e-6)
    p = a * math.sqrt(3) / 2
    n_x = round(WIDTH / (2 * radius))
    pos = [((k + 0.5 * (r % 2)) * a, radius * (1 - 1e-6) + r * p) for r in range(n_rows) for k in range(n_x)]
    s = system(np.array(pos), np.full(len(pos), radius), width=n_x * a, lay=layer(
        radius_min_m=radius, radius_max_m=radius, k_n=k_n, friction=0.0))  # fmt: skip
    k, m = s.stiffness_operator()
    height = n_rows * p  # each row stands for one row period of the continuum
    u = np.zeros(3 * s.n)
    u[1::3] = np.sin(0.5 * math.pi * (s.pos[:, 1] + 0.5 * p - radius) / height)
    f_rayleigh = math.sqrt(u @ (k @ u) / (u @ (m * u))) / (2 * math.pi)
    v_p = math.sqrt(9 * k_n * a**2 / (8 * s.mass[0]))
    return f_rayleigh, v_p / (4 * height)


def test_the_crystal_column_rings_at_its_continuum_frequency():
    f, f_continuum = crystal_f1_hz(R, K_N, 40)
    assert f == pytest.approx(f_continuum, rel=0.02)


def test_halving_the_grains_keeps_the_frequency_only_when_k_scales_with_the_radius():
    f_coarse, _ = crystal_f1_hz(R, K_N, 40)
    f_literal, _ = crystal_f1_hz(R / 2, K_N, 80)  # the same column, k_n as given
    f_consistent, _ = crystal_f1_hz(R / 2, K_N * 0.5, 80)  # k_n x r / r_ref
    assert f_literal / f_coarse == pytest.approx(math.sqrt(2), rel=0.02)
    assert f_consistent / f_coarse == pytest.approx(1.0, abs=0.02)


def soil(**kw):
    return SoilConfig.from_parameters({"n_layers": 2, "deposit_height_m": 0.4, "width_m": 0.3, **kw})


def test_the_reference_radius_scales_each_layers_stiffness_by_its_radius():
    r_ref = grain_mean_radius_m(400, 0.4, 0.3)
    coarse = soil(n_grains=400, stiffness_reference_radius_m=r_ref).deposit
    fine = soil(n_grains=1600, stiffness_reference_radius_m=r_ref).deposit
    literal = soil(n_grains=1600).deposit
    assert coarse.mean_radius_m == pytest.approx(r_ref, rel=1e-12)
    for c, f, lit in zip(coarse.layers, fine.layers, literal.layers, strict=True):
        assert c.k_n == pytest.approx(K_N, rel=1e-12) and lit.k_n == K_N
        assert f.k_n == pytest.approx(0.5 * K_N, rel=1e-12)  # four times the grains: half the radius
        assert f.k_s / f.k_n == pytest.approx(c.k_s / c.k_n, rel=1e-12)
    # an explicit stiffness scale applies on top; a preset changes no stiffness
    softer = soil(n_grains=1600, stiffness_reference_radius_m=r_ref, stiffness_scale=0.6).deposit
    assert softer.layers[0].k_n == pytest.approx(0.6 * 0.5 * K_N, rel=1e-12)
    medium = soil(n_grains=1600, stiffness_reference_radius_m=r_ref, preset="medium").deposit
    assert medium.layers == fine.layers


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"stiffness_reference_radius_m": -0.01}, r"stiffness_reference_radius_m.*\(0, 1\]"),
        ({"stiffness_reference_radius_m": float("nan")}, "stiffness_reference_radius_m"),
        ({"stiffness_reference_radius_m": 0.01, "mass_model": "disk"}, "disk mass at a fixed thickness"),
    ],
)
def test_a_reference_radius_that_cannot_hold_is_refused(kw, match):
    with pytest.raises(ConfigError, match=match):
        soil(n_grains=400, **kw)


def test_the_accuracy_ladder_refines_the_grains_of_the_scenes_own_sand():
    from master.cosim.scene import plan_from_dict
    from master.studies.accuracy import ladders, variant

    sand = {"n_layers": 2, "n_grains": 400, "deposit_height_m": 0.4, "width_m": 0.3}
    plan = plan_from_dict({"run": {"duration_s": 0.1, "step_s": 1e-3}, "soil": sand})
    levels = ladders(plan)["n_grains"]
    assert levels == [100, 200, 400]
    k = [soil(**variant(plan, "n_grains", n).soil).deposit.layers[0].k_n for n in levels]
    assert k[-1] == K_N  # the scene's own grains: its own k, exactly (the same cached deposit)
    assert k[0] == pytest.approx(2 * K_N, rel=1e-12)  # twice the radius, twice the stiffness
    disk = plan.with_changes(soil={**plan.soil, "mass_model": "disk"})
    assert soil(**variant(disk, "n_grains", 100).soil).deposit.layers[0].k_n == K_N


@pytest.mark.parametrize("quick", [True, False])
def test_reproduce_at_a_finer_grain_count_keeps_the_papers_sand(quick):
    """`sandframe reproduce --grains N`: the paper's column in N grains of the paper's sand -
    each preset's k_n at four times the grains is half the paper's grain count's, the column's
    size unchanged; without --grains (or at the paper's count) the soil is the paper's as given."""
    from master.studies.reproduce import paper_soil

    base = paper_soil(quick)
    assert "stiffness_reference_radius_m" not in base and paper_soil(quick, base["n_grains"]) == base
    fine = paper_soil(quick, 4 * base["n_grains"])
    assert {k: fine[k] for k in base if k != "n_grains"} == {k: v for k, v in base.items() if k != "n_grains"}
    for preset in ("dense", "loose"):
        coarse = SoilConfig.from_parameters({**base, "preset": preset}).deposit
        refined = SoilConfig.from_parameters({**fine, "preset": preset}).deposit
        assert refined.n_grains == 4 * coarse.n_grains
        for c, f in zip(coarse.layers, refined.layers, strict=True):
            assert f.k_n == pytest.approx(0.5 * c.k_n, rel=1e-12)
            assert f.k_s == pytest.approx(0.5 * c.k_s, rel=1e-12)


def test_reproduce_refuses_a_grain_count_before_it_runs():
    from master.studies.reproduce import paper_soil

    with pytest.raises(ConfigError, match=r"reproduce --grains: n_grains = 3 is not allowed.*n_layers = 4"):
        paper_soil(True, 3)
