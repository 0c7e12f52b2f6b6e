"""The first mode's damping from the ring-down after a broadband base motion stops
(master.analysis.column.free_decay_damping), on synthetic records whose damping is known: a
two-mode oscillator discretised exactly, and the viscoelastic continuum column of
`sandframe deposit` driven by white noise that stops."""

import math

import numpy as np
import pytest
from scipy import signal

from master.analysis.column import continuum_transfer, free_decay_damping

FS = 1000.0


def _two_modes(zetas, freqs, t_rest, t_end, noise=0.0, seed=3):
    """Surface acceleration of two base-driven modes (exact zero-order-hold discretisation of
    x'' + 2 z w x' + w^2 x = u), white noise until ``t_rest``, zero after."""
    rng = np.random.default_rng(seed)
    n = int(t_end * FS) + 1
    t = np.arange(n) / FS
    u = rng.standard_normal(n) * (t < t_rest)
    y = np.zeros(n)
    for z, f in zip(zetas, freqs, strict=True):
        w = 2 * math.pi * f
        a = np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
        sysd = signal.cont2discrete((a, np.array([[0.0], [1.0]]), np.array([[-w * w, -2 * z * w]]),
                                     np.array([[0.0]])), 1 / FS, method="zoh")  # fmt: skip
        _, out, _ = signal.dlsim(sysd, u, t=t)
        y += out[:, 0] / np.std(out[:, 0])
    return t, y + noise * rng.standard_normal(n)


@pytest.mark.parametrize("zeta", [0.005, 0.02, 0.05])
def test_ring_down_of_an_exact_oscillator_gives_back_its_damping(zeta):
    t, y = _two_modes((zeta, 0.03), (16.0, 45.0), t_rest=4.0, t_end=5.5, noise=0.01)
    res = free_decay_damping(t, y, 16.3, 4.0)  # f1 as a 1 Hz grid reads it, not exactly
    assert res["damping_ratio"] == pytest.approx(zeta, rel=0.05)
    lo, hi = res["damping_ratio_ci95"]
    assert lo <= res["damping_ratio"] <= hi
    assert res["frequency_hz"] == pytest.approx(16.0 * math.sqrt(1 - zeta**2), rel=0.01)
    assert res["cycles"] >= 4 and res["r2"] > 0.9


@pytest.mark.parametrize("noise", [0.0, 0.2])
def test_a_slow_ring_down_is_read_with_its_uncertainty(noise):
    """zeta 0.003 at 11.7 Hz falls 20 % in the 1 s tail: the rate is read, its CI holds it."""
    t, y = _two_modes((0.003, 0.03), (11.7, 33.0), t_rest=4.0, t_end=5.0, noise=noise)
    res = free_decay_damping(t, y, 11.7, 4.0)
    assert res["damping_ratio"] == pytest.approx(0.003, rel=0.15)
    lo, hi = res["damping_ratio_ci95"]
    assert lo < 0.003 < hi and hi - lo < 0.003


def test_ring_down_of_the_continuum_column_gives_back_its_damping():
    """The deposit's own model (a hysteretic column, f1 = v / 4H) ringing after white noise: the
    decay rate of a mode of M (1 + 2 i zeta) is zeta omega_1 (to first order in zeta)."""
    height, v, zeta, rho = 1.9, 130.0, 0.01, 1600.0
    n = int(8.0 * FS)
    t = np.arange(n) / FS
    rng = np.random.default_rng(11)
    x = rng.standard_normal(n) * (t < 4.0)  # 4 s of noise, then 4 s at rest (no wrap-around)
    f = np.fft.rfftfreq(n, 1 / FS)
    y = np.fft.irfft(np.fft.rfft(x) * continuum_transfer(f, [(height, v, zeta, rho)]), n)
    keep = t <= 5.5
    res = free_decay_damping(t[keep], y[keep], v / (4 * height), 4.0)
    assert res["damping_ratio"] == pytest.approx(zeta, rel=0.05)
    assert res["frequency_hz"] == pytest.approx(v / (4 * height), rel=0.01)


def test_a_tail_too_short_or_without_a_mode_is_said_not_guessed():
    t, y = _two_modes((0.02, 0.03), (16.0, 45.0), t_rest=4.0, t_end=4.2)
    short = free_decay_damping(t, y, 16.0, 4.0)
    assert short["damping_ratio"] is None and "past the base's rest" in short["note"]
    # noise that never stops: nothing rings down
    t = np.arange(6000) / FS
    noise = np.random.default_rng(5).standard_normal(t.size)
    res = free_decay_damping(t, noise, 16.0, 4.0)
    assert res["damping_ratio"] is None and res["note"]
    # f1 whose band reaches past the Nyquist frequency is refused with the numbers
    assert "Nyquist" in free_decay_damping(t, noise, 400.0, 4.0)["note"]
