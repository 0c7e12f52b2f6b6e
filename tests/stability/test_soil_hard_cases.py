"""Hard soil cases stay finite and bounded (or are refused before they run)."""

import numpy as np
import pytest

from soil_fmu.config import Excitation
from soil_fmu.model import SoilModel
from tests.deposits import small_config


def shake(cfg, steps=150, h=1e-3):
    model = SoilModel(cfg)
    peak = 0.0
    for k in range(steps):
        model.advance(k * h, h)
        peak = max(peak, abs(model.surface_acceleration))
    return model, peak


def test_two_g_base_lifts_grains_off_and_stays_bounded():
    # Displacement amplitude for a peak acceleration of 2 g at 20 Hz: A = 2 g / w^2.
    w = 2 * np.pi * 20.0
    model, peak = shake(small_config(excitation=Excitation(amplitude=2 * 9.81 / w**2)))
    assert np.all(np.isfinite(model.system.pos))
    assert model.max_overlap_ratio < 0.1
    # Bound: impacts can spike the band mean, but a 240-grain column cannot exceed the
    # base's peak by orders of magnitude without an instability.
    assert peak < 100 * 2 * 9.81


def test_hundred_times_stiffer_grains_get_a_smaller_step():
    # 60 grains: the stiffness is the hard case; its 10x more settling steps stay cheap.
    soft = SoilModel(small_config(n_grains=60))
    stiff, peak = shake(small_config(n_grains=60, k_n=1.2e8, k_s=9.6e7), steps=20)
    # dt ~ 1/sqrt(k): 100x stiffer -> 10x smaller step.
    assert stiff.dt_s == pytest.approx(soft.dt_s / 10, rel=1e-6)
    assert np.isfinite(peak) and np.all(np.isfinite(stiff.system.pos))


def test_two_hundred_hz_input_is_bounded():
    model, peak = shake(small_config(excitation=Excitation(frequency_hz=200.0, amplitude=4e-6)), steps=100)
    assert np.isfinite(peak) and peak < 1e3


def test_loose_deposit_runs():
    from dataclasses import replace

    from soil_fmu.config import apply_preset

    cfg = small_config()
    cfg = replace(cfg, deposit=apply_preset(cfg.deposit, "loose"))
    model, peak = shake(cfg, steps=100)
    assert np.isfinite(peak)
