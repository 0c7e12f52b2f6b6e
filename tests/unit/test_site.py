"""Site-response measures (master.analysis.site) against closed forms and independent methods."""

import math

import numpy as np
import pytest
from scipy import linalg, signal

from master.analysis.site import (
    G,
    arias,
    depth_profile,
    konno_ohmachi,
    nigam_jennings,
    response_spectrum,
    sdof_response,
    transfer_function,
)


def test_nigam_jennings_coefficients_are_the_exact_discretisation():
    """Against expm of the system augmented with a linear input (an independent derivation)."""
    dt, z = 2e-3, 0.05
    periods = np.array([0.02, 0.1, 0.5, 2.0])
    a, b = nigam_jennings(periods, z, dt)
    for k, T in enumerate(periods):
        w = 2 * math.pi / T
        m = np.array([[0, 1, 0, 0], [-w * w, -2 * z * w, -1, 0], [0, 0, 0, 1], [0, 0, 0, 0]], dtype=float)
        e = linalg.expm(m * dt)
        # state [x, v, a, slope]: a_{i+1} = a_i + slope dt -> B = [G0 - G1/dt, G1/dt]
        g0, g1 = e[:2, 2], e[:2, 3]
        np.testing.assert_allclose(a[k], e[:2, :2], rtol=1e-9, atol=1e-14)
        np.testing.assert_allclose(b[k], np.column_stack([g0 - g1 / dt, g1 / dt]), rtol=1e-7, atol=1e-16)


def test_step_input_is_reproduced_to_round_off():
    """A constant input is piecewise linear, so the recursion is exact."""
    T, z, a0 = 0.25, 0.05, 2.0
    w = 2 * math.pi / T
    wd = w * math.sqrt(1 - z * z)
    t = np.arange(0.0, 2.0, 1e-3)
    x, _ = sdof_response(t, np.full(t.size, a0), T, z)
    exact = -(a0 / w**2) * (
        1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t))
    )
    np.testing.assert_allclose(x[0], exact, rtol=0, atol=1e-12 * a0 / w**2)


def test_harmonic_input_matches_the_closed_form_response():
    T, z, A, f = 0.2, 0.05, 3.0, 7.0
    w, om = 2 * math.pi / T, 2 * math.pi * f
    wd = w * math.sqrt(1 - z * z)
    t = np.arange(0.0, 3.0, 1e-4)
    x, _ = sdof_response(t, A * np.sin(om * t), T, z)
    d = (w * w - om * om) ** 2 + (2 * z * w * om) ** 2
    xp = -A * ((w * w - om * om) * np.sin(om * t) - 2 * z * w * om * np.cos(om * t)) / d
    xp0, vp0 = 2 * z * w * om * A / d, -A * (w * w - om * om) * om / d
    c1 = -xp0
    c2 = (-vp0 + z * w * c1) / wd
    exact = xp + np.exp(-z * w * t) * (c1 * np.cos(wd * t) + c2 * np.sin(wd * t))
    # exact for the piecewise-linear input; the sine's curvature between samples is (om dt)^2 small
    assert np.max(np.abs(x[0] - exact)) < 1e-5 * np.max(np.abs(exact))


def test_psa_agrees_with_scipy_lsim_on_a_random_record():
    rng = np.random.default_rng(11)
    t = np.arange(0.0, 4.0, 5e-3)
    acc = np.convolve(rng.normal(0, 1, t.size), np.ones(5) / 5, mode="same")
    periods, z = np.array([0.05, 0.2, 1.0]), 0.05
    spec = response_spectrum(t, acc, periods, z)
    for k, T in enumerate(periods):
        w = 2 * math.pi / T
        sys = signal.StateSpace([[0, 1], [-w * w, -2 * z * w]], [[0], [-1]], [[1, 0]], [[0]])
        _, y, _ = signal.lsim(sys, acc, t, interp=True)
        assert spec["sd_m"][k] == pytest.approx(np.max(np.abs(y)), rel=1e-6)
        assert spec["psa_m_s2"][k] == pytest.approx(w * w * np.max(np.abs(y)), rel=1e-6)


def test_psa_agrees_with_eqsig_on_an_at2_like_record():
    """eqsig (a test-only dependency): an independent Nigam-Jennings implementation. It takes
    2 pi as 6.2831853 (1e-9 relative) and puts the PGA below six sampling steps, so the
    comparison starts there."""
    from eqsig import sdof as eqsig_sdof

    rng = np.random.default_rng(3)
    dt = 0.005
    t = np.arange(0.0, 10.0, dt)
    envelope = (t / 2.0) ** 2 * np.exp(-t / 1.5)
    acc = 2.0 * envelope * np.convolve(rng.normal(size=t.size), np.ones(3) / 3, mode="same")
    periods = np.geomspace(6 * dt, 3.0, 25)
    ours = response_spectrum(t, acc, periods, 0.05)
    sd, _, sa = eqsig_sdof.pseudo_response_spectra(acc, dt, periods, 0.05)
    np.testing.assert_allclose(ours["sd_m"], sd, rtol=1e-6)
    np.testing.assert_allclose(ours["psa_m_s2"], sa, rtol=1e-6)


def test_h1_recovers_a_known_linear_filter_from_white_noise():
    """Bedrock: white noise; surface: an SDOF's absolute acceleration (f0 = 12 Hz, 10 %)."""
    rng = np.random.default_rng(5)
    dt, f0, z = 1e-3, 12.0, 0.10
    t = np.arange(2**16) * dt
    x = rng.normal(0.0, 1.0, t.size)
    w0 = 2 * math.pi * f0
    sys = signal.StateSpace([[0, 1], [-w0 * w0, -2 * z * w0]], [[0], [-1]], [[-w0 * w0, -2 * z * w0]], [[0]])
    _, y, _ = signal.lsim(sys, x, t, interp=True)
    # Welch's resolution bias is largest at the resonance: segments of 4096 samples resolve
    # 0.24 Hz against the oscillator's 2.4 Hz half-power band (1024 samples: 15 % there).
    tf = transfer_function(t, y, x, nperseg=4096)
    f = tf["frequency_hz"]
    om = 2 * math.pi * f
    exact = np.abs((w0 * w0 + 2j * z * w0 * om) / (w0 * w0 - om * om + 2j * z * w0 * om))
    band = (f > 1.0) & (f < 60.0)
    err = np.abs(tf["amplitude"][band] - exact[band]) / exact[band]
    assert err.max() < 0.03  # the H1 estimate within 3 % from 1 to 60 Hz
    assert tf["coherence"][band].min() > 0.97  # a noiseless linear system is coherent


def test_arias_intensity_of_a_sine_in_closed_form():
    A, f, T = 2.0, 5.0, 4.0  # a whole number of periods
    t = np.linspace(0.0, T, 40001)
    res = arias(t, A * np.sin(2 * math.pi * f * t))
    assert res["arias_m_s"] == pytest.approx(math.pi * A * A * T / (4 * G), rel=1e-6)
    assert res["significant_duration_s"] == pytest.approx(0.9 * T, abs=1.0 / f)  # stationary: 5-95 %


def test_konno_ohmachi_keeps_a_constant_and_smooths_a_spike():
    f = np.linspace(0.0, 50.0, 501)
    np.testing.assert_allclose(konno_ohmachi(f, np.full(f.size, 3.0)), 3.0, rtol=1e-12)
    spike = np.zeros(f.size)
    spike[200] = 1.0
    sm = konno_ohmachi(f, spike)
    assert sm.max() < 0.5 and sm[200] == sm.max()


def test_bad_input_is_refused_with_its_name():
    t = np.array([0.0, 0.1, 0.3, 0.4])
    with pytest.raises(ValueError, match="not uniformly sampled"):
        response_spectrum(t, np.zeros(4))
    with pytest.raises(ValueError, match="damping = 1.0 is not allowed"):
        nigam_jennings([0.1], 1.0, 1e-3)
    with pytest.raises(ValueError, match="nperseg = 4 is not allowed"):
        transfer_function(np.arange(100) * 1e-3, np.zeros(100), np.ones(100), nperseg=4)


def _standing_wave(heights, t, top=1.0, c=200.0, f=30.0, u0=1e-5):
    """A 1D elastic column on a moving base, steady state: u(z, t) = U(z) sin wt with
    U(z) = u0 cos(k (H - z)) / cos(k H) (free top, stress-free), k = w / c."""
    w, k = 2 * math.pi * f, 2 * math.pi * f / c
    shape = u0 * np.cos(k * (top - np.asarray(heights))) / math.cos(k * top)
    return shape[:, None] * np.sin(w * t)[None, :], w, k, shape


def test_depth_profile_of_an_elastic_column_in_closed_form():
    t = np.arange(0, 1.0, 1e-4)
    z = np.array([0.0, 0.25, 0.5, 0.75, 0.98])  # bedrock, 3 probes, the surface band
    u, w, k, shape = _standing_wave(z, t)
    names = ["bedrock", "probe1", "probe2", "probe3", "surface"]
    sig = {}
    for j, name in enumerate(names):
        sig[f"{name}_displacement"] = u[j]
        sig[f"{name}_acceleration"] = -w * w * u[j]
    geometry = {"probe_heights_m": z[1:4].tolist(), "surface_band_height_m": z[4], "settled_height_m": 1.0}
    prof = depth_profile(t, sig, geometry)
    peaks = [p["peak_acceleration_m_s2"] for p in prof["points"]]
    np.testing.assert_allclose(peaks, w * w * np.abs(shape), rtol=1e-6)
    rms = [p["rms_acceleration_m_s2"] for p in prof["points"]]
    np.testing.assert_allclose(rms, w * w * np.abs(shape) / math.sqrt(2), rtol=1e-3)
    assert [p["depth_m"] for p in prof["points"]] == pytest.approx(1.0 - z)
    assert prof["points"][-1]["peak_over_bedrock"] == pytest.approx(abs(shape[-1] / shape[0]), rel=1e-6)
    # each layer's strain is its mean strain: (U(z2) - U(z1)) / (z2 - z1), exactly
    exact = np.abs(np.diff(shape) / np.diff(z))
    np.testing.assert_allclose([L["peak_strain"] for L in prof["layers"]], exact, rtol=1e-6)
    # ... which the continuum strain dU/dz = u0 k sin(k (H - z)) / cos(kH) at the layer middle
    # approaches for thin layers (a second-order check of the convention)
    mid = 0.5 * (z[1:] + z[:-1])
    cont = 1e-5 * k * np.sin(k * (1.0 - mid)) / math.cos(k)
    np.testing.assert_allclose(exact, np.abs(cont), rtol=0.05)
    # the steady window: from 0.5 s the same steady state
    late = depth_profile(t, sig, geometry, t_from=0.5)
    assert late["from_s"] == pytest.approx(0.5)
    assert late["layers"][0]["peak_strain"] == pytest.approx(prof["layers"][0]["peak_strain"], rel=1e-3)


def test_depth_profile_strain_sign_is_extension_positive():
    t = np.linspace(0, 1, 101)
    sig = {"bedrock_displacement": np.zeros_like(t), "surface_displacement": 1e-4 * t,  # the top rises
           "bedrock_acceleration": np.zeros_like(t), "surface_acceleration": np.zeros_like(t),
           "probe1_displacement": 0.5e-4 * t, "probe1_acceleration": np.zeros_like(t)}  # fmt: skip
    prof = depth_profile(t, sig, {"probe_heights_m": [0.5], "surface_band_height_m": 1.0})
    assert prof["layers"][0]["peak_extension"] == pytest.approx(1e-4)
    assert prof["layers"][0]["peak_compression"] == 0.0


def test_no_probes_no_depth_profile():
    t = np.linspace(0, 1, 101)
    assert depth_profile(t, {"surface_acceleration": t}, {}) is None
    assert depth_profile(t, {"surface_acceleration": t}, {"probe_heights_m": []}) is None


def test_the_steady_window_says_when_it_found_no_first_mode_or_lies_inside_the_ramp():
    from master.analysis.site import steady_from

    rng = np.random.default_rng(3)
    t = np.arange(4096) * 1e-3
    # Two independent noises: no coherence anywhere, so no first mode. The window used to be
    # the whole run (settling 0) with its start's spike, labelled steady.
    out = steady_from(t, rng.normal(size=t.size), rng.normal(size=t.size))
    assert out["f1_hz"] is None and out["steady_from_s"] == pytest.approx(t[-1] / 2)
    assert "no first mode found" in out["note"] and not out["within_ramp"]
    # A ramp longer than the run: the (capped) window lies inside it, and says so.
    x = np.sin(2 * np.pi * 20 * t)
    out = steady_from(t, 2 * x + 0.01 * rng.normal(size=t.size), x, t_ramp_s=10.0)
    assert out["within_ramp"] and "lies inside the ramp" in out["note"]
    assert out["steady_from_s"] == pytest.approx(t[-1] / 2)


def test_the_default_spectrum_periods_stay_within_half_the_record():
    # A 0.3 s record cannot say what a 2 s oscillator does (it has not swung once): the default
    # periods end at half the record; a long record keeps the usual 2 s.
    from master.analysis.site import default_periods

    short = default_periods(np.arange(301) * 1e-3)
    assert short[-1] == pytest.approx(0.15) and short[0] == pytest.approx(0.005)
    assert default_periods(np.arange(10_001) * 1e-3)[-1] == pytest.approx(2.0)
