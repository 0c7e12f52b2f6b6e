"""Newmark average acceleration against an exact state-space discretisation.

Reference: for z = [x, v], z' = A z + B u with u held constant over each step,
z_{n+1} = expm(A dt) z_n + (int_0^dt expm(A s) ds) B u_n exactly (zero-order hold);
both are read off expm of the augmented matrix [[A, B], [0, 0]] dt.
"""

import math

import numpy as np
import pytest
import scipy.linalg

from frame_fmu.config import ColumnConfig, Crack, Damping, FrameConfig, Storey, StructureConfig
from frame_fmu.model import FrameModel
from frame_fmu.newmark import AverageAcceleration
from sandframe_common.errors import ConfigError

OMEGA = 2 * math.pi * 5.0  # 5 Hz oscillator
ZETA = 0.05


def exact_zoh(m, c, k, dt, inputs):
    n = m.size
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -k / m[:, None]
    a[n:, n:] = -c / m[:, None]
    b = np.concatenate([np.zeros(n), -np.ones(n)])  # relative coordinates: load -a_base
    aug = np.zeros((2 * n + 1, 2 * n + 1))
    aug[: 2 * n, : 2 * n] = a
    aug[: 2 * n, -1] = b
    phi = scipy.linalg.expm(aug * dt)
    z = np.zeros(2 * n)
    out = []
    for u in inputs:
        z = phi[: 2 * n, : 2 * n] @ z + phi[: 2 * n, -1] * u
        out.append(z[:n].copy())
    return np.array(out)


def newmark_run(m, c, k, dt, inputs):
    integ = AverageAcceleration(m, c, k)
    out = []
    for u in inputs:
        integ.advance(u, dt, 1)
        out.append(integ.x.copy())
    return np.array(out)


def sdof():
    m = np.array([1.0])
    k = np.array([[OMEGA**2]])
    c = np.array([[2 * ZETA * OMEGA]])
    return m, c, k


def harmonic_inputs(dt, duration, omega_f=0.6 * OMEGA, amp=1.0):
    n = round(duration / dt)
    t_mid = (np.arange(n) + 0.5) * dt
    return amp * np.sin(omega_f * t_mid)


def test_steady_state_error_below_1e3_of_peak_at_a_hundredth_period():
    # Steady-state harmonic response (5 % damping, forcing at 0.6 w_n): after 20 periods the
    # start-up transient has decayed to exp(-zeta w t) ~ 2e-3 of itself. The trapezoidal
    # rule's transfer function is then off by O((w dt)^2 / 12) ~ 3e-4 at dt = T/100. The
    # transient alone would accumulate phase error 2 pi (w dt)^2/12 per period; that part is
    # covered by the convergence-order test below.
    m, c, k = sdof()
    period = 2 * math.pi / OMEGA
    dt = period / 100
    u = harmonic_inputs(dt, 30 * period)
    ref = exact_zoh(m, c, k, dt, u)[:, 0]
    got = newmark_run(m, c, k, dt, u)[:, 0]
    window = slice(20 * 100, None)
    assert np.max(np.abs(got[window] - ref[window])) < 1e-3 * np.max(np.abs(ref[window]))


def test_second_order_convergence():
    m, c, k = sdof()
    period = 2 * math.pi / OMEGA
    errs = []
    for div in (20, 40, 80):
        dt = period / div
        u = harmonic_inputs(dt, 4 * period)
        errs.append(np.max(np.abs(newmark_run(m, c, k, dt, u) - exact_zoh(m, c, k, dt, u))))
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    # Second order: halving dt divides the error by ~4 (the input is held identically by both).
    for r in ratios:
        assert 3.6 < r < 4.4


def frame_model(**kw):
    return FrameModel(StructureConfig(**kw))


def test_undamped_free_vibration_conserves_energy():
    model = frame_model(damping=Damping(kind="none"))
    integ = model.integrator
    integ.x[:] = [1e-3, 2e-3, 2.5e-3, 3e-3]
    e0 = integ.energy()
    period = 1.0 / model.modal.frequency_hz[0]
    energies = []
    for _ in range(2000):
        integ.advance(0.0, period / 37.3, 1)
        energies.append(integ.energy())
    # Trapezoidal rule on a linear undamped system conserves the quadratic energy exactly:
    # only round-off remains.
    assert np.max(np.abs(np.array(energies) / e0 - 1.0)) < 1e-10


def test_damping_only_removes_energy():
    model = frame_model()
    integ = model.integrator
    integ.x[:] = [1e-3, 2e-3, 2.5e-3, 3e-3]
    energies = [integ.energy()]
    for _ in range(500):
        integ.advance(0.0, 1e-3, 1)
        energies.append(integ.energy())
    assert np.all(np.diff(energies) <= 1e-15 * energies[0])
    assert energies[-1] < 0.05 * energies[0]


@pytest.mark.parametrize("ratio", [0.95, 0.99])
def test_deep_cracks_stay_stable(ratio):
    # a/h = 0.99 softens one element by orders of magnitude: a stiff-soft contrast.
    col = ColumnConfig(n_elements=20, cracks=(Crack(depth_ratio=ratio, element=0),))
    model = frame_model(kind="column", column=col)
    for step in range(3000):
        model.advance(step * 1e-4, 1e-4, 9.81 * math.sin(2 * math.pi * 20 * step * 1e-4))
    x = model.displacement_m
    assert np.all(np.isfinite(x))
    # Bound: static response to 1 g, amplified by at most 1 / (2 zeta) = 10, of the whole
    # column's mass on the cracked flexibility.
    flex = np.linalg.inv(model.stiffness)
    static = flex @ (model.chain.mass_kg * 9.81)
    assert np.max(np.abs(x)) < 10.0 * np.max(static)


@pytest.mark.parametrize("which", ["longest", "shortest"])
def test_step_ten_times_a_period_stays_bounded(which):
    model = frame_model(damping=Damping(kind="none"))
    f = model.modal.frequency_hz
    h = 10.0 / (f[0] if which == "longest" else f[-1])
    integ = model.integrator
    integ.x[:] = [1e-3, 2e-3, 2.5e-3, 3e-3]
    e0 = integ.energy()
    for _ in range(200):
        integ.advance(0.0, h, 1)
    # Unconditional stability: no growth at all (energy conserved to round-off).
    assert integ.energy() == pytest.approx(e0, rel=1e-9)


def test_undamped_resonance_grows_linearly():
    # Base acceleration a0 sin(w t) at resonance, undamped, from rest:
    # x(t) = a0/(2 w^2) (w t cos w t - sin w t): envelope a0 t / (2 w).
    m, c, k = sdof()
    c = c * 0.0
    period = 2 * math.pi / OMEGA
    dt = period / 200
    a0 = 1.0
    u = harmonic_inputs(dt, 30 * period, omega_f=OMEGA, amp=a0)
    x = newmark_run(m, c, k, dt, u)[:, 0]
    per = round(period / dt)
    peaks = np.array([np.max(np.abs(x[i * per : (i + 1) * per])) for i in range(30)])
    t_peak = (np.arange(30) + 1.0) * period
    slope = np.polyfit(t_peak, peaks, 1)[0]
    assert slope == pytest.approx(a0 / (2 * OMEGA), rel=0.03)
    # Linear, not exponential: equal increments per cycle (second differences ~ 0).
    incr = np.diff(peaks[5:])
    assert np.std(incr) < 0.05 * np.mean(incr)


def test_substeps_match_finer_communication_step():
    model_a = frame_model(max_step_s=2.5e-4)
    model_b = frame_model()
    for step in range(400):
        u = 3.0 * math.sin(2 * math.pi * 20 * (step + 0.5) * 1e-3)
        model_a.advance(step * 1e-3, 1e-3, u)
        for sub in range(4):
            model_b.advance(step * 1e-3 + sub * 2.5e-4, 2.5e-4, u)
    np.testing.assert_allclose(model_a.displacement_m, model_b.displacement_m, rtol=1e-10, atol=1e-18)


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_input_refused(bad):
    model = frame_model()
    with pytest.raises(ConfigError, match=r"base_acceleration = .* at t = 0.5 s .* finite"):
        model.advance(0.5, 1e-3, bad)


def test_non_positive_step_refused():
    with pytest.raises(ConfigError, match=r"step size h = 0.0 .* > 0"):
        frame_model().advance(0.0, 0.0, 1.0)


def test_base_reaction_is_total_inertia():
    model = frame_model(frame=FrameConfig(storeys=(Storey(floor_mass_kg=1000.0),)))
    model.advance(0.0, 1e-3, 2.0)
    assert model.base_reaction_n == pytest.approx(1000.0 * model.acceleration_m_s2[0], rel=1e-14)
