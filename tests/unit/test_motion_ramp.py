"""The bedrock's onset (issue 12, item 3): a cosine ramp with a consistent triple, and the
paper's impulsive start kept as it was."""

import math

import numpy as np
import pytest

from sandframe_common.motion import HARMONIC_KINDS, harmonic_mean_acceleration, harmonic_motion

A, F = 4e-4, 20.0
W = 2 * math.pi * F


@pytest.mark.parametrize("kind", list(HARMONIC_KINDS))
def test_the_ramped_triple_is_consistent_and_starts_at_rest(kind):
    code, t_ramp = HARMONIC_KINDS[kind], 3 / F
    assert harmonic_motion(code, A, W, 0.0, t_ramp) == (0.0, 0.0, 0.0)
    h = 1e-6
    for t in np.linspace(0.003, 0.3, 40):  # through the ramp and well after it
        y0, v0, a0 = harmonic_motion(code, A, W, t - h, t_ramp)
        y1, v1, a1 = harmonic_motion(code, A, W, t + h, t_ramp)
        _, v, a = harmonic_motion(code, A, W, t, t_ramp)
        scale_v, scale_a = max(abs(v0), abs(v1), 1e-12), max(abs(a0), abs(a1), 1e-9)
        assert (y1 - y0) / (2 * h) == pytest.approx(v, rel=1e-6, abs=1e-9 * scale_v + 1e-12)
        assert (v1 - v0) / (2 * h) == pytest.approx(a, rel=1e-6, abs=1e-6 * scale_a + 1e-9)


@pytest.mark.parametrize("kind", list(HARMONIC_KINDS))
def test_continuous_at_the_end_of_the_ramp_and_the_full_amplitude_after_it(kind):
    code, t_ramp = HARMONIC_KINDS[kind], 2 / F
    left = harmonic_motion(code, A, W, t_ramp * (1 - 1e-12), t_ramp)
    right = harmonic_motion(code, A, W, t_ramp, t_ramp)
    np.testing.assert_allclose(left, right, rtol=1e-8, atol=1e-9 * A * W * W)  # round-off of the peaks
    t = np.linspace(t_ramp, t_ramp + 0.2, 50)
    prescribed = {"displacement": 0, "velocity": 1, "acceleration": 2}[kind]
    got = np.array([harmonic_motion(code, A, W, x, t_ramp)[prescribed] for x in t])
    np.testing.assert_allclose(got, A * np.sin(W * t), rtol=0, atol=1e-12 * A)


def test_no_ramp_is_the_papers_impulsive_start_unchanged():
    t = 0.0123
    s, c = math.sin(W * t), math.cos(W * t)
    assert harmonic_motion(0, A, W, t, 0.0) == (A * s, A * W * c, -A * W * W * s)
    assert harmonic_motion(0, A, W, 0.0, 0.0)[1] == A * W  # the base starts moving at A w


def test_the_step_mean_acceleration_is_the_velocity_change():
    t0, t1 = 0.01, 0.011
    code, t_ramp = HARMONIC_KINDS["displacement"], 2 / F
    v0, v1 = harmonic_motion(code, A, W, t0, t_ramp)[1], harmonic_motion(code, A, W, t1, t_ramp)[1]
    assert harmonic_mean_acceleration(code, A, W, t0, t1, t_ramp) == pytest.approx((v1 - v0) / (t1 - t0))
