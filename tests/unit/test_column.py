"""The continuum column and the identification of `sandframe deposit` (master.analysis.column)
on synthetic data: a viscoelastic column's own transfer function, driven by white noise with
measurement noise, must give back its P-wave velocity and damping."""

import math

import numpy as np
import pytest

from master.analysis.column import (
    arrival_speed,
    continuum_transfer,
    identify_column,
    resonances,
    travel_time,
)
from master.analysis.site import transfer_function

H, V, ZETA, RHO = 0.4, 170.0, 0.03, 1500.0


def test_one_layer_is_one_over_cos_and_equal_layers_are_one_layer():
    f = np.linspace(0.0, 600.0, 601)
    w = 2 * math.pi * f
    k = w / (V * np.sqrt(1 + 2j * ZETA))
    np.testing.assert_allclose(continuum_transfer(f, [(H, V, ZETA, RHO)]), 1 / np.cos(k * H), rtol=1e-12)
    four = [(H / 4, V, ZETA, RHO)] * 4
    np.testing.assert_allclose(
        continuum_transfer(f, four), continuum_transfer(f, [(H, V, ZETA, RHO)]), rtol=1e-10
    )
    # a stiffer bottom half raises f1 (layered, not uniform)
    layered = [(H / 2, V, ZETA, RHO), (H / 2, 1.5 * V, ZETA, RHO)]
    amp = np.abs(continuum_transfer(f, layered))
    assert f[np.argmax(amp[:300])] > V / (4 * H)


def test_resonances_of_a_lightly_damped_column_are_the_odd_quarter_waves():
    f = np.linspace(0, 800, 8001)
    amp = np.abs(continuum_transfer(f, [(H, V, 0.005, RHO)]))
    found = resonances(f, amp, np.ones_like(f), n_max=3)
    expected = [(2 * n - 1) * V / (4 * H) for n in (1, 2, 3)]
    np.testing.assert_allclose([r["frequency_hz"] for r in found], expected, rtol=1e-3)
    assert found[0]["damping_ratio_half_power"] == pytest.approx(0.005, rel=0.1)


@pytest.mark.parametrize("zeta", [0.01, 0.03, 0.08])
def test_white_noise_through_a_continuum_column_gives_back_its_velocity_and_damping(zeta):
    fs, n = 1000.0, 16000
    rng = np.random.default_rng(7)
    x = rng.standard_normal(n)
    f = np.fft.rfftfreq(n, 1 / fs)
    y = np.fft.irfft(np.fft.rfft(x) * continuum_transfer(f, [(H, V, zeta, RHO)]), n)
    y += 0.03 * np.std(y) * rng.standard_normal(n)  # measurement noise
    t = np.arange(n) / fs
    tf = transfer_function(t, y, x, nperseg=2048)
    res = identify_column(tf["frequency_hz"], tf["amplitude"], tf["coherence"], H, RHO)
    assert res["continuum_fit"]["v_p_m_s"] == pytest.approx(V, rel=0.01)
    assert res["continuum_fit"]["damping_ratio"] == pytest.approx(zeta, rel=0.1)
    assert res["v_p_from_4Hf1_m_s"] == pytest.approx(V, rel=0.02)
    assert res["f2_over_f1"] == pytest.approx(3.0, rel=0.02)
    assert res["continuum_fit"]["rms_log10_ratio"] < 0.05
    assert res["constrained_modulus_from_4Hf1_pa"] == pytest.approx(RHO * res["v_p_from_4Hf1_m_s"] ** 2)


def test_at_a_coarse_resolution_f1_stays_first_and_what_is_not_resolved_is_said():
    """The issue's case: at a coarse grid the first peak's coherence falls below 0.8 (Welch
    leakage); the summary once named the third resonance as the peak. f1 must stay f1."""
    fs, n = 1000.0, 4000
    rng = np.random.default_rng(1)
    x = rng.standard_normal(n)
    f = np.fft.rfftfreq(n, 1 / fs)
    y = np.fft.irfft(np.fft.rfft(x) * continuum_transfer(f, [(H, V, 0.02, RHO)]), n)
    tf = transfer_function(t_s=np.arange(n) / fs, surface=y, bedrock=x, nperseg=128)  # 7.8 Hz bins
    res = identify_column(tf["frequency_hz"], tf["amplitude"], tf["coherence"], H, RHO)
    first = res["resonances"][0]
    assert first["frequency_hz"] == pytest.approx(V / (4 * H), rel=0.05)  # f1, not f2
    assert first["coherent"] is False and first["half_power_resolved"] is False
    assert "coherence" in res["note"] and "fewer than 6 bins" in res["note"]
    assert res["f2_over_f1"] == pytest.approx(3.0, rel=0.05)


def test_the_travel_time_of_a_pulse_that_changes_shape_on_its_way():
    t = np.arange(0, 0.02, 1e-5)
    pulse = lambda t0, width: np.exp(-(((t - t0) / width) ** 2))  # noqa: E731
    base = pulse(0.002, 2e-4)
    late = 2.0 * pulse(0.002 + 3.3e-3, 2.6e-4)  # doubled and widened, 3.3 ms later
    assert travel_time(t, base, late, 0.012) == pytest.approx(3.3e-3, abs=2e-6)
    speed = arrival_speed([0.0, 0.1, 0.2, 0.3], [0.001, 0.0015, 0.002, 0.0025])
    assert speed["v_p_m_s"] == pytest.approx(200.0) and speed["interval_v_p_m_s"] == pytest.approx(
        [200.0] * 3
    )


def test_a_runs_summary_refines_its_grid_until_f1_is_resolved_and_says_when_it_cannot():
    from master.analysis.column import resonance_summary

    fs, n = 1000.0, 4096  # quarter segments give 0.98 Hz bins, half ones 0.49 Hz
    rng = np.random.default_rng(3)
    x = rng.standard_normal(n)
    f = np.fft.rfftfreq(n, 1 / fs)
    t = np.arange(n) / fs
    y = np.fft.irfft(np.fft.rfft(x) * continuum_transfer(f, [(H, V, 0.02, RHO)]), n)  # band 4.2 Hz
    out = resonance_summary(t, y, x)
    assert out["nperseg"] == 2048 and "note" not in out
    assert out["resonances"][0]["frequency_hz"] == pytest.approx(V / (4 * H), rel=0.01)
    assert out["resonances"][0]["damping_ratio_half_power"] == pytest.approx(0.02, rel=0.15)
    y = np.fft.irfft(np.fft.rfft(x) * continuum_transfer(f, [(H, V, 0.002, RHO)]), n)  # band 0.4 Hz
    out = resonance_summary(t, y, x)
    assert "note" in out and out["resonances"][0]["frequency_hz"] == pytest.approx(V / (4 * H), rel=0.02)


@pytest.mark.parametrize(
    "layers",
    [
        [(0.4, 180.0, 0.02, 1500.0)],  # one layer: f1 = v / 4H = 112.5 Hz
        [(0.1, 150.0, 0.03, 1450.0), (0.15, 190.0, 0.02, 1500.0), (0.2, 220.0, 0.01, 1550.0)],
    ],
)
def test_the_continuum_column_is_pystratas_linear_column(layers):
    # An independent code for the same 1D wave problem (a layered viscoelastic column on a
    # rigid base, input "within" at the base, output at the free surface): pystrata's
    # linear-elastic propagation, with its complex modulus set to ours, G (1 + 2 i zeta)
    # ("seed"; its default "kramer" form differs by zeta^2: 1 % at these peaks). The two agree
    # to round-off (measured: 2e-14 relative).
    pytest.importorskip("pystrata", reason="the crosscheck extra is not installed")
    from master.analysis.column import continuum_transfer
    from master.analysis.crosscheck import pystrata_transfer

    f = np.linspace(1.0, 600.0, 600)
    theirs = pystrata_transfer(f, layers, modulus="seed")
    ours = continuum_transfer(f, layers)
    np.testing.assert_allclose(ours, theirs, rtol=1e-10)
