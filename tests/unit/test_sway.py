"""Sway: the crack's bending compliance, the cracked storey and cantilever, the matrix Newmark.

Each physics check is against a closed form or an independent derivation (see each test)."""

import math

import numpy as np
import pytest
import scipy.linalg
from numpy.polynomial import polynomial as P

from frame_fmu.config import ConfigError, StructureConfig
from frame_fmu.model import FrameModel
from frame_fmu.newmark import AverageAcceleration, MatrixAverageAcceleration
from frame_fmu.structure import rayleigh_coefficients
from frame_fmu.sway import (
    bending_compliance_function,
    cantilever_matrices,
    condensed_storey_stiffness,
    fixed_fixed_ratio,
    rotational_crack_compliance,
)

E = 32_164_195.1e3
B = D = 0.60
I = B * D**3 / 12.0
EI = E * I
L = 3.0
RHO_A = 2500.0 * B * D


def test_ostachowicz_polynomial_is_the_energy_release_integral_of_tadas_bending_factor():
    # The compliance of an edge crack in bending is c = 72 pi (1 - nu^2) / (E b d^2) *
    # int_0^r s F(s)^2 ds with Tada's F(s) = 1.122 - 1.40 s + 7.33 s^2 - 13.08 s^3 + 14.0 s^4
    # (0.2 % to s = 0.6); 72 pi / (E b d^2) = 6 pi d / (E I), so f(r) is that integral. The
    # published polynomial is a fit of it: within 0.6 % to a/d = 0.6.
    F = [1.122, -1.40, 7.33, -13.08, 14.0]
    integral = P.polyint(P.polymul([0.0, 1.0], P.polymul(F, F)))
    for r in np.linspace(0.02, 0.6, 30):
        assert bending_compliance_function(r) == pytest.approx(P.polyval(r, integral), rel=6e-3)
    c = rotational_crack_compliance(E, I, D, 0.2, 0.4)
    assert c == pytest.approx(72 * math.pi * 0.96 / (E * B * D**2) * P.polyval(0.4, integral), rel=6e-3)


def test_dimarogonas_is_17_to_24_percent_less_compliant():
    # The module docstring's claim, at nu = 0 (Dimarogonas' form has no Poisson factor).
    ratios = [
        rotational_crack_compliance(E, I, D, 0.0, r, "dimarogonas")
        / rotational_crack_compliance(E, I, D, 0.0, r)
        for r in (0.05, 0.3, 0.6)
    ]
    assert ratios[0] == pytest.approx(0.83, abs=0.01)
    assert ratios[-1] == pytest.approx(0.76, abs=0.01)
    assert ratios[0] > ratios[1] > ratios[2]


def test_crack_deeper_than_the_bending_range_is_refused_by_name():
    assert rotational_crack_compliance(E, I, D, 0.2, 0.0) == 0.0
    with pytest.raises(ConfigError, match=r"crack depth ratio = 0.7 .*a/d <= 0.6"):
        rotational_crack_compliance(E, I, D, 0.2, 0.7)
    with pytest.raises(ConfigError, match="crack_compliance_form = 'rizos'"):
        bending_compliance_function(0.3, "rizos")


@pytest.mark.parametrize("depth", [0.1, 0.3, 0.6])
@pytest.mark.parametrize("xi", [0.0, 0.1, 0.25, 0.5, 0.7, 1.0])
def test_cracked_storey_matches_the_closed_form(depth, xi):
    # Beam elements condensed to the floor's translation against
    # k / k0 = (1 + rho) / (1 + 4 rho (1 - 3 xi + 3 xi^2)), rho = E I c / L.
    c = rotational_crack_compliance(E, I, D, 0.2, depth)
    k0 = 12.0 * EI / L**3
    assert condensed_storey_stiffness(EI, L) == pytest.approx(k0, rel=1e-13)
    k = condensed_storey_stiffness(EI, L, [(xi, c)])
    assert k / k0 == pytest.approx(fixed_fixed_ratio(EI * c / L, xi), rel=1e-11)


def test_crack_at_mid_height_changes_nothing_and_a_deep_end_crack_tends_to_a_quarter():
    k0 = 12.0 * EI / L**3
    assert condensed_storey_stiffness(EI, L, [(0.5, 1e-3)]) == pytest.approx(k0, rel=1e-10)
    # A hinge at the base (c -> inf) leaves a fixed-guided cantilever: 3 E I / L^3 = k0 / 4.
    assert condensed_storey_stiffness(EI, L, [(0.0, 1e3)]) / k0 == pytest.approx(0.25, rel=1e-6)
    # Two cracks, at base and top, soften more than one (compliances add in the sway mode).
    c = rotational_crack_compliance(E, I, D, 0.2, 0.5)
    one, two = (condensed_storey_stiffness(EI, L, cr) for cr in ([(0.0, c)], [(0.0, c), (1.0, c)]))
    assert two < one < k0


@pytest.mark.parametrize("x_c", [0.0, 0.3, 1.25, 2.9])
def test_cantilever_tip_flexibility_is_exact(x_c):
    # Tip flexibility of a clamped-free beam with a rotational spring at x_c:
    # L^3 / (3 E I) + c (L - x_c)^2 (the spring turns the part above rigidly).
    c = rotational_crack_compliance(E, I, D, 0.2, 0.5)
    s = cantilever_matrices(L, EI, RHO_A, 7, [(x_c, c)])
    f = np.zeros(s.stiffness.shape[0])
    f[s.node_dof[-1]] = 1.0
    tip = np.linalg.solve(s.stiffness, f)[s.node_dof[-1]]
    assert tip == pytest.approx(L**3 / (3 * EI) + c * (L - x_c) ** 2, rel=1e-11)


def _freqs(s):
    return np.sqrt(scipy.linalg.eigh(s.stiffness, s.mass, eigvals_only=True)) / (2 * math.pi)


def test_cantilever_modes_converge_to_euler_bernoulli():
    # Intact: f_n = (beta_n L)^2 / (2 pi L^2) sqrt(E I / (rho A)), beta L = 1.8751, 4.6941.
    ref = np.array([1.875104, 4.694091]) ** 2 / (2 * math.pi * L**2) * math.sqrt(EI / RHO_A)
    # Consistent-mass Hermite elements converge as h^4: 40 elements leave mode 2 within 2e-7.
    f = _freqs(cantilever_matrices(L, EI, RHO_A, 40))[:2]
    np.testing.assert_allclose(f, ref, rtol=1e-6)
    # Cracked: consistent mass gives upper bounds that fall monotonically with refinement.
    c = rotational_crack_compliance(E, I, D, 0.2, 0.4)
    seq = np.array([_freqs(cantilever_matrices(L, EI, RHO_A, n, [(0.6, c)]))[:3] for n in (2, 5, 10, 40)])
    assert (np.diff(seq, axis=0) <= 1e-9).all()
    assert abs(seq[-2, 0] / seq[-1, 0] - 1) < 1e-6  # f1 settled at 10 elements
    assert seq[-1, 0] < ref[0]  # the crack softens


def test_matrix_newmark_equals_the_lumped_one_for_a_lumped_chain():
    rng = np.random.default_rng(3)
    m = rng.uniform(1e4, 1e5, 4)
    k = FrameModel(StructureConfig()).stiffness
    c = 1e-3 * k + 0.5 * np.diag(m)
    a, b = AverageAcceleration(m, c, k), MatrixAverageAcceleration(m, c, k, np.ones(4))
    for step in range(200):
        g = math.sin(0.05 * step)
        a.advance(g, 1e-3, 2)
        b.advance(g, 1e-3, 2)
    np.testing.assert_allclose(b.x, a.x, rtol=1e-10, atol=1e-16)


@pytest.mark.parametrize("n_sub", [1, 3])
def test_the_matrix_newmarks_step_map_is_the_scheme_step_by_step(n_sub):
    # The step map (one product a communication step) against the scheme written out here with
    # a linear solve per step, on the cracked cantilever: translations and rotations of very
    # different scales, a consistent mass, Rayleigh damping, 3000 steps of a varying input.
    # Against their peaks, x and v agree to 1e-11 here and a to 1e-6: a = M^-1 (f - C v - K x)
    # cancels large terms in the stiff rotations, and two step-by-step codings (an explicit
    # inverse, a solve) differ by as much (3e-7 to 1.3e-6 of the peak, measured).
    s = cantilever_matrices(L, EI, RHO_A, 10, [(0.0, rotational_crack_compliance(E, I, D, 0.2, 0.5))])
    m, k, r = s.mass, s.stiffness, s.influence
    c = 0.5 * m + 2e-4 * k
    it = MatrixAverageAcceleration(m, c, k, r)
    h = 1e-3
    dt = h / n_sub
    keff = k + 2 / dt * c + 4 / dt**2 * m
    x, v = np.zeros(r.size), np.zeros(r.size)
    diff, peak = np.zeros(3), np.zeros(3)
    for step in range(3000):
        g = 3.0 * math.sin(0.07 * step) + math.sin(0.31 * step)
        it.advance(g, h, n_sub)
        f = -m @ r * g
        a = np.linalg.solve(m, f - c @ v - k @ x)
        for _ in range(n_sub):
            x_new = np.linalg.solve(keff, f + c @ (2 / dt * x + v) + m @ (4 / dt**2 * x + 4 / dt * v + a))
            v = 2 / dt * (x_new - x) - v
            x = x_new
            a = np.linalg.solve(m, f - c @ v - k @ x)
        for j, (ours, theirs) in enumerate(((it.x, x), (it.v, v), (it.a, a))):
            diff[j] = max(diff[j], np.max(np.abs(ours - theirs)))
            peak[j] = max(peak[j], np.max(np.abs(theirs)))
    assert (peak > 0).all()
    assert diff[0] < 1e-9 * peak[0] and diff[1] < 1e-9 * peak[1]
    assert diff[2] < 1e-5 * peak[2]


def test_undamped_cantilever_conserves_energy_in_free_vibration():
    s = cantilever_matrices(L, EI, RHO_A, 8, [(0.0, rotational_crack_compliance(E, I, D, 0.2, 0.5))])
    it = MatrixAverageAcceleration(s.mass, np.zeros_like(s.stiffness), s.stiffness, s.influence)
    it.advance(5.0, 2e-3, 1)  # a kick
    e0 = it.energy()
    it.advance(0.0, 2.0, 1000)
    assert it.energy() == pytest.approx(e0, rel=1e-10)


def test_frame_sway_steady_state_matches_the_frequency_response():
    # Harmonic base acceleration at 3 Hz near lateral f1: the long-run amplitude of the top's
    # relative displacement against |(K - w^2 M + i w C)^-1 (-M r)| (a linear solve, no time
    # stepping). Newmark's period error at dt = 1 ms, w dt = 0.019: under 1e-4.
    model = FrameModel(StructureConfig())
    sw = model.sway
    w = 2 * math.pi * 3.0
    m = np.diag(sw.mass)
    h = np.linalg.solve(sw.stiffness - w**2 * m + 1j * w * model.sway_damping, -m @ sw.influence)
    dt, top = 1e-3, []
    for k in range(12000):
        t = k * dt
        # the mean of sin over the step, as the soil reports it
        a = (math.cos(w * t) - math.cos(w * (t + dt))) / (w * dt)
        model.advance(t, dt, 0.0, a)
        if k >= 10000:
            top.append(model.displacement_x_m[-1])
    assert max(np.abs(top)) == pytest.approx(abs(h[-1]), rel=2e-3)


def test_vertical_only_run_is_unchanged_and_sway_stays_at_rest():
    a, b = FrameModel(StructureConfig()), FrameModel(StructureConfig())
    for k in range(50):
        a.advance(k * 1e-3, 1e-3, math.sin(0.3 * k))
        b.advance(k * 1e-3, 1e-3, math.sin(0.3 * k), 0.0)
    assert np.array_equal(a.displacement_m, b.displacement_m)
    assert not b.sway_moving and b.base_shear_n == 0.0 and not b.displacement_x_m.any()


def test_horizontal_input_to_a_structure_that_cannot_sway_is_refused_and_undone():
    model = FrameModel(StructureConfig.from_parameters({"storey_crack_depth_ratios": (0.7,)}))
    assert "a/d <= 0.6" in model.sway_refusal
    model.advance(0.0, 1e-3, 0.1)
    x = model.displacement_m.copy()
    with pytest.raises(ConfigError, match="base_acceleration_x = 0.5 m/s2 .*cannot sway"):
        model.advance(1e-3, 1e-3, 0.1, 0.5)
    assert np.array_equal(model.displacement_m, x) and model.time_s == pytest.approx(1e-3)


def test_paper_frame_sways_at_3_23_hz_and_its_damping_is_five_percent_on_modes_1_and_2():
    model = FrameModel(StructureConfig())
    f = model.sway_modal.frequency_hz
    assert f[0] == pytest.approx(3.23, abs=0.005)
    bm, bk = rayleigh_coefficients(StructureConfig().damping, 2 * math.pi * f)
    for w in 2 * math.pi * f[:2]:
        assert bm / (2 * w) + bk * w / 2 == pytest.approx(0.05, rel=1e-12)


def test_sway_state_round_trips_and_an_old_state_restores_at_rest():
    model = FrameModel(StructureConfig())
    for k in range(20):
        model.advance(k * 1e-3, 1e-3, 0.1, 0.3)
    state = model.get_state()
    other = FrameModel(StructureConfig())
    other.set_state(state)
    np.testing.assert_array_equal(other.displacement_x_m, model.displacement_x_m)
    old = {k: v for k, v in state.items() if not k.endswith("_x") and k != "sway_moving"}
    other.set_state(old)
    assert not other.sway_moving and not other.displacement_x_m.any()


def test_column_sway_nodes_are_the_axial_nodes_and_the_last_is_the_tip():
    # A crack between grid nodes adds a node; the outputs stay at the axial model's heights.
    model = FrameModel(
        StructureConfig.from_parameters(
            {"structure_kind": "column", "column_crack_depth_ratio": 0.4, "column_crack_height_m": 1.25}
        )
    )
    np.testing.assert_allclose(model.sway.heights_m, model.chain.height_m, rtol=1e-12)
    assert model.sway.stiffness.shape[0] == 2 * 10 + 3  # 10 free grid nodes; the crack node: u, two thetas
    with pytest.raises(ConfigError, match=r"column_crack_height_m = 3.5 is not allowed"):
        StructureConfig.from_parameters({"structure_kind": "column", "column_crack_height_m": 3.5})
