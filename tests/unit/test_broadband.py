"""Broadband base motions (sandframe_common.broadband): white noise and a log sweep, each
against what it promises, and through the soil base and the bedrock twin like the other kinds:
the base velocity and displacement are the acceleration's exact integrals."""

import math

import numpy as np
import pytest

from master.cosim.bedrock import Bedrock
from master.cosim.scene import SceneError, plan_from_dict
from sandframe_common.broadband import log_sweep, taper_s, white_noise
from sandframe_common.errors import ConfigError
from soil_fmu.config import SoilConfig
from soil_fmu.model import SoilModel
from tests.deposits import SMALL_SOIL

LO, HI, T = 5.0, 100.0, 2.0


def test_white_noise_has_its_rms_its_band_and_starts_and_ends_at_rest():
    t, a = white_noise(0.5, LO, HI, T, seed=3)
    full = (t >= taper_s(T, LO)) & (t <= T - taper_s(T, LO))
    assert math.sqrt(np.mean(a[full] ** 2)) == pytest.approx(0.5, rel=0.01)
    assert a[0] == 0.0 and abs(a[-1]) < 1e-12
    assert abs(np.trapezoid(a, t)) < 1e-12 * np.max(np.abs(a))  # the velocity returns to 0
    power = np.abs(np.fft.rfft(a)) ** 2
    f = np.fft.rfftfreq(a.size, t[1] - t[0])
    inside = (f >= 0.8 * LO) & (f <= 1.05 * HI)  # the tapers widen the band by ~1/taper
    assert power[inside].sum() > 0.99 * power.sum()
    mid = (f > 2 * LO) & (f < 0.8 * HI)  # flat: no third of the band holds more than half
    thirds = np.array_split(power[mid], 3)
    assert max(x.sum() for x in thirds) < 0.5 * power[mid].sum()
    np.testing.assert_array_equal(white_noise(0.5, LO, HI, T, seed=3)[1], a)  # deterministic
    assert not np.allclose(white_noise(0.5, LO, HI, T, seed=4)[1], a)


def test_the_sweep_rises_exponentially_from_start_to_end_frequency():
    t, a = log_sweep(1.0, LO, HI, T)
    assert np.max(np.abs(a)) == pytest.approx(1.0)
    assert abs(np.trapezoid(a, t)) < 1e-12
    # instantaneous frequency from successive upward zero crossings, away from the tapers
    up = np.flatnonzero((a[:-1] < 0) & (a[1:] >= 0))
    tc = t[up] - a[up] * (t[up + 1] - t[up]) / (a[up + 1] - a[up])
    mid_t, f_meas = 0.5 * (tc[1:] + tc[:-1]), 1.0 / np.diff(tc)
    keep = (mid_t > 0.3) & (mid_t < T - 0.3)
    f_exact = LO * np.exp(mid_t[keep] * math.log(HI / LO) / T)
    np.testing.assert_allclose(f_meas[keep], f_exact, rtol=0.02)


@pytest.mark.parametrize("kind", ["white_noise", "sweep"])
def test_through_the_soil_base_and_the_bedrock_the_motion_is_the_records_integral(kind):
    params = {**SMALL_SOIL, "excitation_kind": kind, "amplitude": 0.5, "band_low_hz": 10.0,
              "band_high_hz": 150.0, "signal_duration_s": 0.4}  # fmt: skip
    cfg = SoilConfig.from_parameters(params)
    exc = cfg.excitation
    rec_t, rec_a = np.array(exc.record_time_s), np.array(exc.record_acceleration_m_s2)
    model = SoilModel(cfg)
    twin = Bedrock({"kind": kind, "amplitude": 0.5, "frequency_hz": 20.0, "band_low_hz": 10.0,
                    "band_high_hz": 150.0, "signal_duration_s": 0.4})  # fmt: skip
    h, n = 1e-3, 450  # past the signal's end: zero acceleration there, the base at rest
    v_exact = np.concatenate([[0.0], np.cumsum(0.5 * (rec_a[1:] + rec_a[:-1]) * np.diff(rec_t))])
    y = v = 0.0
    for k in range(n):
        model.advance(k * h, h)
        a_k = model.bedrock_acceleration
        # One motion, soil or not (the soil's output is its base velocity change / h: round-off
        # of the velocity, 1e-10 m/s2 at most here).
        assert a_k == pytest.approx(twin.mean_acceleration(k * h, (k + 1) * h), rel=0, abs=1e-10)
        y, v = y + v * h + 0.5 * a_k * h * h, v + a_k * h  # constant acceleration over the step
        t1 = min((k + 1) * h, rec_t[-1])
        assert model.bedrock_velocity == pytest.approx(np.interp(t1, rec_t, v_exact), abs=1e-12)
        assert model.bedrock_displacement == pytest.approx(y, rel=1e-9, abs=1e-15)
    assert abs(model.bedrock_velocity) < 1e-12  # the signal ended at rest


def test_a_scene_gets_the_runs_length_and_a_small_strain_amplitude_by_default_and_bad_bands_are_named():
    plan = plan_from_dict(
        {"run": {"duration_s": 1.0}, "bedrock": {"kind": "white_noise"}, "soil": SMALL_SOIL}
    )
    b = plan.bedrock
    assert (
        b["signal_duration_s"] == 1.0
        and b["amplitude"] == 0.5
        and (b["band_low_hz"], b["band_high_hz"]) == (5, 100)
    )
    with pytest.raises((SceneError, ConfigError), match="band_high_hz"):
        plan_from_dict({"run": {"duration_s": 1.0}, "soil": SMALL_SOIL,
                        "bedrock": {"kind": "sweep", "band_low_hz": 50.0, "band_high_hz": 20.0}})  # fmt: skip
    with pytest.raises((SceneError, ConfigError), match="amplitude"):
        plan_from_dict(
            {
                "run": {"duration_s": 1.0},
                "bedrock": {"kind": "white_noise", "amplitude": 5000.0},
                "structure": {},
            }
        )
    with pytest.raises((SceneError, ConfigError), match="at least 4 periods of band_low_hz"):
        plan_from_dict({"run": {"duration_s": 0.3}, "bedrock": {"kind": "sweep"}, "soil": SMALL_SOIL})
