"""A study member's metrics (master.studies.members.member_metrics): the deposit's measured
state and, under a broadband base motion, f1, its damping and v_p = 4 H f1."""

import numpy as np
import pytest

from master.analysis.column import continuum_transfer
from master.studies.members import member_metrics

H, V, ZETA = 0.4, 170.0, 0.02


def signals(n=8192, fs=1000.0):
    rng = np.random.default_rng(5)
    x = rng.standard_normal(n)
    f = np.fft.rfftfreq(n, 1 / fs)
    y = np.fft.irfft(np.fft.rfft(x) * continuum_transfer(f, [(H, V, ZETA, 1500.0)]), n)
    return np.arange(n) / fs, {"surface_acceleration": y, "bedrock_acceleration": x}


def test_a_broadband_member_reports_f1_damping_and_the_quarter_wave_velocity():
    t, sig = signals()
    info = {
        "settled_height_m": H,
        "deposit": {"packing_fraction": 0.83, "coordination_number": 4.1, "k0": None},
    }
    m = member_metrics(sig, t, info, broadband=True)
    assert m["f1_hz"] == pytest.approx(V / (4 * H), rel=0.01)
    assert m["v_p_4Hf1_m_s"] == pytest.approx(V, rel=0.01)
    assert m["f1_damping_ratio_half_power"] == pytest.approx(ZETA, rel=0.15)
    assert m["deposit_packing_fraction"] == 0.83 and m["deposit_coordination_number"] == 4.1
    assert "deposit_k0" not in m  # not measured: left out, not invented


def test_a_harmonic_member_reports_no_resonance():
    t, sig = signals()
    m = member_metrics(sig, t, {"settled_height_m": H}, broadband=False)
    assert "f1_hz" not in m and "v_p_4Hf1_m_s" not in m
    assert m["amplification_peak"] > 0


def test_the_surface_settlement_is_the_sinking_relative_to_the_base():
    t = np.linspace(0.0, 1.0, 1001)
    base = 1e-4 * np.sin(2 * np.pi * 5 * t)  # the base ends where it began
    surface = base * 2.0 - 0.003 * t  # amplified, and sinking 3 mm over the run
    m = member_metrics({"bedrock_displacement": base, "surface_displacement": surface}, t)
    assert m["surface_settlement_m"] == pytest.approx(0.003, rel=1e-9)


def ringing(zeta, seed):
    """(t, signals) of the continuum column under white noise for 6 s, then the base at rest
    to 8 s (16.4 s computed, so the circular convolution does not wrap into the record)."""
    fs, n = 1000.0, 16384
    t = np.arange(n) / fs
    x = np.random.default_rng(seed).standard_normal(n) * (t < 6.0)
    f = np.fft.rfftfreq(n, 1 / fs)
    y = np.fft.irfft(np.fft.rfft(x) * continuum_transfer(f, [(H, V, zeta, 1500.0)]), n)
    keep = t <= 8.0
    return t[keep], {"surface_acceleration": y[keep], "bedrock_acceleration": x[keep]}


def test_a_member_whose_noise_stops_reads_f1_over_the_noise_and_its_damping_from_the_ring_down():
    """f1 from H1 over the noise, and the damping from the ring-down (the half-power band of
    the 0.65 Hz bins does not resolve 0.005)."""
    zeta = 0.005
    t, sig = ringing(zeta, 8)
    m = member_metrics(sig, t, {"settled_height_m": H}, broadband=True, rest_from_s=6.0)
    assert m["f1_hz"] == pytest.approx(V / (4 * H), rel=0.01)
    assert m["f1_damping_ratio_free_decay"] == pytest.approx(zeta, rel=0.05)
    # without the rest time the tail is read as part of the noise and no ring-down is looked for
    assert "f1_damping_ratio_free_decay" not in member_metrics(sig, t, {"settled_height_m": H}, True)


def test_the_rest_time_is_the_broadband_signal_end_when_the_scene_stops_it_early():
    from master.studies.members import _rest_from

    noise = {"kind": "white_noise", "signal_duration_s": 4.0}
    assert _rest_from({"run": {"duration_s": 5.0}, "bedrock": noise}) == 4.0
    assert _rest_from({"run": {"duration_s": 5.0}, "bedrock": {"kind": "white_noise"}}) is None  # fills it
    assert _rest_from({"bedrock": {"kind": "sine", "signal_duration_s": 4.0}}) is None
    assert _rest_from({"run": {"start_from": "runs/x@1.0"}, "bedrock": noise}) is None


def test_a_runs_site_summary_reads_the_ring_down_after_a_noise_that_stops():
    from master.output.rundir import site_summary

    zeta = 0.005
    t, sig = ringing(zeta, 9)
    site = site_summary(t, sig, {}, rest_from_s=6.0)
    assert site["resonances"]["resonances"][0]["frequency_hz"] == pytest.approx(V / (4 * H), rel=0.01)
    assert site["resonances"]["free_decay"]["damping_ratio"] == pytest.approx(zeta, rel=0.05)
    assert "ring-down" in site["resonances"]["note"]
    assert "free_decay" not in site_summary(t, sig, {})["resonances"]
