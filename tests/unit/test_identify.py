"""Crack identification from natural frequencies (issue 12, item 4), on synthetic data."""

import numpy as np
import pytest

from master.analysis.identify import estimate_frequencies, frame_frequencies, identify
from sandframe_common.errors import ConfigError


def test_uniform_damage_is_recovered_within_0_02_from_four_frequencies_with_1_percent_noise():
    rng = np.random.default_rng(2)
    for truth in (0.3, 0.5, 0.7):
        f = frame_frequencies([truth] * 4)
        for _ in range(4):
            r = identify(f * (1 + 0.01 * rng.normal(size=4)), uniform=True)
            assert abs(r["crack_depth_ratios"][0] - truth) < 0.02
            assert r["std"][0] < 0.02 and "resolved" in r["identifiability"][0]


def test_per_storey_damage_and_what_one_percent_noise_cannot_separate():
    truth = np.array([0.5, 0.3, 0.6, 0.4])
    f = frame_frequencies(truth)
    rng = np.random.default_rng(4)
    # 0.1 % frequency noise: every storey within 0.02
    r = identify(f * (1 + 0.001 * rng.normal(size=4)), noise_rel=0.001)
    np.testing.assert_allclose(r["crack_depth_ratios"], truth, atol=0.02)
    assert r["unresolved_storeys"] == []
    # 1 %: the storeys are not separately resolved, and the reported uncertainty says so
    # honestly: over draws, the truth lies within 3 standard uncertainties of the estimate
    # (the bootstrap's: the linearised one is too small where the problem is nonlinear)
    for _ in range(5):
        r = identify(f * (1 + 0.01 * rng.normal(size=4)), bootstrap=30)
        err = np.abs(np.array(r["crack_depth_ratios"]) - truth)
        assert np.all(err <= 3 * np.array(r["std"]) + 1e-9)
        assert r["unresolved_storeys"] and "cannot tell these apart" in r["identifiability"][-1]


def test_fewer_frequencies_than_storeys_leave_the_split_undetermined():
    r = identify(frame_frequencies([0.6] * 4)[:2])
    assert all(s is None for s in r["std"]) and len(r["unresolved_storeys"]) == 4
    assert "2 frequencies for 4 unknown a/h" in r["identifiability"][-1]


def test_peaks_of_a_known_two_mode_system_are_found():
    rng = np.random.default_rng(0)
    dt = 1e-3
    t = np.arange(2**14) * dt
    x = rng.normal(size=t.size)
    from scipy import signal

    out = np.zeros(t.size)
    for f0 in (12.0, 33.0):  # two well separated lightly damped modes
        w0 = 2 * np.pi * f0
        sys = signal.StateSpace([[0, 1], [-w0 * w0, -0.04 * w0]], [[0], [1]], [[w0 * w0, 0]], [[0]])
        out += signal.lsim(sys, x, t)[1]
    est = estimate_frequencies(t, [out], 2, base=x)
    np.testing.assert_allclose(est["frequencies_hz"], [12.0, 33.0], rtol=0.02)
    alone = estimate_frequencies(t, [out], 2)  # output-only: the same peaks
    np.testing.assert_allclose(alone["frequencies_hz"], [12.0, 33.0], rtol=0.02)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="expected positive numbers"):
        identify([10.0, -3.0])
    with pytest.raises(ValueError, match="the frame has only 4 modes"):
        identify([1, 2, 3, 4, 5])


def test_the_cli_writes_the_result_and_a_plot_against_the_true_a_h(tmp_path, capsys):
    from master.cli import main

    out = tmp_path / "id.json"
    f = frame_frequencies([0.5, 0.3, 0.6, 0.4])
    args = ["identify", "--frequencies", *map(str, f), "--noise", "0.1%", "--out", str(out)]
    assert main([*args, "--true", "0.5", "0.3", "0.6", "0.4"]) == 0
    import json

    r = json.loads(out.read_text())
    assert r["reference"]["crack_depth_ratios"] == [0.5, 0.3, 0.6, 0.4]
    np.testing.assert_allclose(r["crack_depth_ratios"], r["reference"]["crack_depth_ratios"], atol=0.02)
    assert out.with_suffix(".png").stat().st_size > 1000
    assert main([*args, "--true", "0.5", "0.3"]) == 2  # neither one value nor one per storey
    assert "true a/h = [0.5, 0.3] is not allowed: expected 1 or 4 values in [0, 1)" in capsys.readouterr().err


def test_frequencies_no_frame_can_reach_are_not_resolved():
    # Twice the intact frame's frequencies: no crack stiffens a frame. It came back 'resolved'
    # at a/h 0.95 with a fit cost of 1e9.
    intact = frame_frequencies([0.0, 0.0, 0.0, 0.0])
    res = identify(2.0 * intact, noise_rel=0.01)
    assert res["fit"]["consistent"] is False and res["fit"]["max_residual_sigma"] > 3
    assert res["unresolved_storeys"] == [1, 2, 3, 4]
    assert res["identifiability"][0].startswith("no a/h reproduces these frequencies")
    assert not any("(resolved)" in line for line in res["identifiability"])


def test_a_column_is_refused_instead_of_inverting_the_default_frame():
    with pytest.raises(
        ConfigError, match=r"structure_kind = 'column' is not allowed: identify inverts a frame"
    ):
        identify([10.0, 30.0], {"structure_kind": "column"})


def test_the_input_band_keeps_the_gaps_of_a_harmonic_input_and_drops_a_records_tail():
    # Measured on runs: a 20 Hz harmonic through the deposit has 4e-8..1.5e-7 of its line's power
    # at the frame's modes (10.7, 30.3, 45.9 Hz) and harmonics up to 200 Hz at 1e-6 and more;
    # white noise band-limited to 40 Hz falls to 2e-11 at 45 Hz and 5e-19 at 190 Hz.
    from master.analysis.identify import input_band

    f = np.arange(0.0, 500.0, 1.0)
    harmonic = np.full(f.size, 1e-7)
    harmonic[[20, 40, 60, 100, 200]] = [1.0, 1.6e-4, 3.7e-5, 6e-5, 1.6e-6]
    harmonic[f > 300] = 5e-9
    band = input_band(harmonic)
    assert band[:201].all() and not band[201:].any()  # a mode below the line (11 Hz) included
    noise = np.where(f <= 40, 0.5, 1e-11 * np.exp(-(f - 45) / 20))
    band = input_band(noise)
    assert band[:41].all() and not band[41:].any()
