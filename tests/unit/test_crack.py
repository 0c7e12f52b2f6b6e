"""Crack spring (eqs 8-12) and the cracked column's static flexibility."""

import math

import numpy as np
import pytest

from frame_fmu.config import ColumnConfig, Crack, Section
from frame_fmu.crack import compliance_function, crack_spring_stiffness, series_stiffness
from frame_fmu.structure import assemble_stiffness, column_chain
from sandframe_common.errors import ConfigError

SEC = Section()
E, A, H, NU = SEC.youngs_modulus_pa, SEC.area_m2, SEC.depth_m, SEC.poisson


@pytest.mark.parametrize("r", [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9])
def test_compliance_function_is_the_energy_integral_of_the_edge_crack_factor(r):
    # Independent source: the crack compliance follows from the stress-intensity factor by
    # Castigliano, f(a/h) = int_0^(a/h) s F(s)^2 ds, with F the single-edge-cracked strip's
    # geometry factor in tension (Tada, Paris & Irwin, The Stress Analysis of Cracks Handbook):
    # F(s) = 1.12 - 0.231 s + 10.55 s^2 - 21.72 s^3 + 30.39 s^4. Expanding s F^2 and integrating
    # gives 0.6272 r^2 - 0.1725 r^3 + ...: eq (9) is that series with 3-decimal coefficients, so
    # the two agree to the rounding of its leading coefficient, 0.0005/0.627 = 8e-4 (use 1e-3).
    from scipy.integrate import quad

    def geometry_factor(s):
        return 1.12 - 0.231 * s + 10.55 * s**2 - 21.72 * s**3 + 30.39 * s**4

    expected = quad(lambda s: s * geometry_factor(s) ** 2, 0.0, r, epsabs=0.0, epsrel=1e-12)[0]
    assert compliance_function(r) == pytest.approx(expected, rel=1e-3)
    assert compliance_function(0.0) == 0.0


def test_intact_section_is_exactly_the_element():
    assert math.isinf(crack_spring_stiffness(E, A, H, NU, 0.0))
    assert series_stiffness(7.0e9, math.inf) == 7.0e9


@pytest.mark.parametrize("n", [1, 4, 50])
@pytest.mark.parametrize("element", [0, "last"])
def test_tip_flexibility_is_bar_plus_crack(n, element):
    # Static: a unit tip load gives tip displacement L/(EA) + 1/k_x whatever N is, since
    # the N series elements add to L/(EA) and the crack spring adds 1/k_x (eqs 8, 10).
    ratio = 0.6
    e = 0 if element == 0 else n - 1
    col = ColumnConfig(n_elements=n, cracks=(Crack(depth_ratio=ratio, element=e),))
    chain = column_chain(col)
    k = assemble_stiffness(chain.element_stiffness_n_m)
    load = np.zeros(n)
    load[-1] = 1.0
    tip = np.linalg.solve(k, load)[-1]
    expected = col.length_m / (E * A) + 1.0 / crack_spring_stiffness(E, A, H, NU, ratio)
    assert tip == pytest.approx(expected, rel=1e-12)


def test_two_cracks_add_their_compliances():
    n, r1, r2 = 8, 0.3, 0.5
    col = ColumnConfig(
        n_elements=n, cracks=(Crack(depth_ratio=r1, element=2), Crack(depth_ratio=r2, height_m=2.9))
    )
    chain = column_chain(col)
    tip = np.linalg.solve(assemble_stiffness(chain.element_stiffness_n_m), np.eye(n)[-1])[-1]
    expected = 3.0 / (E * A) + sum(1.0 / crack_spring_stiffness(E, A, H, NU, r) for r in (r1, r2))
    assert tip == pytest.approx(expected, rel=1e-12)


def test_rigid_translation_of_unsupported_assembly_gives_zero_force():
    col = ColumnConfig(n_elements=12, cracks=(Crack(depth_ratio=0.8, element=5),))
    k_free = assemble_stiffness(column_chain(col).element_stiffness_n_m, clamped=False)
    force = k_free @ np.ones(13)
    # Round-off relative to the largest entry of K.
    assert np.max(np.abs(force)) <= 1e-12 * np.max(np.abs(k_free))
    assert np.allclose(k_free, k_free.T)


def test_stiffness_falls_monotonically_with_depth_and_recovers_intact():
    ratios = np.linspace(0.0, 0.95, 96)
    k_elem = 10 * E * A / 3.0
    kd = np.array([series_stiffness(k_elem, crack_spring_stiffness(E, A, H, NU, r)) for r in ratios])
    assert np.all(np.diff(kd) < 0.0)
    assert kd[0] == k_elem
    # a/h -> 0: k_x ~ 1/r^2 -> inf, so k^D -> k; at r = 1e-4 the relative drop is ~1e-7.
    tiny = series_stiffness(k_elem, crack_spring_stiffness(E, A, H, NU, 1e-4))
    assert tiny == pytest.approx(k_elem, rel=1e-6)


@pytest.mark.parametrize("bad", [-0.1, 1.0, 1.5, float("nan")])
def test_depth_ratio_out_of_range_is_refused(bad):
    with pytest.raises(ConfigError, match=r"depth_ratio = .* expected 0 <= a/h < 1"):
        Crack(depth_ratio=bad, element=0)


@pytest.mark.parametrize(
    ("field", "param", "value"),
    [
        ("width_m", "section_width_m", 0.0),
        ("depth_m", "section_depth_m", -1.0),
        ("youngs_modulus_pa", "youngs_modulus_pa", float("nan")),
        ("youngs_modulus_pa", "youngs_modulus_pa", 1e300),  # extreme: would overflow the eigenproblem
    ],
)
def test_bad_section_is_refused(field, param, value):
    # The message names the FMU/scene parameter, the value and the allowed interval.
    with pytest.raises(ConfigError, match=rf"^{param} = .* expected a finite number in \S+, \S+\]"):
        Section(**{field: value})
