"""The settled, shaken deposit (SoilModel): statics, signals, refusals, caching."""

import math

import numpy as np
import pytest

from sandframe_common.errors import ConfigError
from soil_fmu.config import Deposit, Excitation, Layer, Numerics, apply_preset
from soil_fmu.model import SoilModel
from tests.soil_scenes import small_config, small_deposit


@pytest.fixture(scope="module")
def settled():
    return SoilModel(small_config(), use_cache=True)


def test_settled_deposit_carries_its_weight_and_is_at_rest(settled):
    s = settled.system
    weight = float(np.sum(s.mass)) * 9.81
    # Static: the base carries the whole deposit; the residual is the settling threshold.
    assert settled.base_force == pytest.approx(weight, rel=1e-3)
    scale = float(np.sum(s.mass * 9.81 * s.radius))
    assert s.kinetic_energy() <= 1e-7 * scale
    assert settled.n_surface_grains > 10
    assert 0.2 < settled.deposit_height_m < 0.4


def test_second_model_loads_the_cached_deposit(settled):
    again = SoilModel(small_config(), use_cache=True)
    assert again.from_cache
    np.testing.assert_array_equal(again.system.pos, settled.system.pos)


def test_time_step_from_lightest_grain_and_stiffest_contact(settled):
    s = settled.system
    tc = 2 * math.pi * math.sqrt(0.5 * s.mass.min() / s.kn.max())
    assert settled.contact_period_s == pytest.approx(tc, rel=1e-12)
    assert settled.dt_s == pytest.approx(min(0.02 * tc, 0.5 * settled.stability_limit_s), rel=1e-12)
    assert settled.dt_s < settled.stability_limit_s


def test_low_frequency_shaking_is_not_amplified(settled):
    # Quasi-static: at 5 Hz, far below the deposit's first vertical mode (hundreds of Hz for
    # 0.3 m), the whole column moves with the base: surface/base peak ratio -> 1.
    model = SoilModel(
        small_config(excitation=Excitation(kind="acceleration", amplitude=1.0, frequency_hz=5.0))
    )
    h = 1e-3
    surf, base = [], []
    for k in range(400):
        model.advance(k * h, h)
        surf.append(model.surface_acceleration)
        base.append(model.bedrock_acceleration)
    ratio = np.max(np.abs(surf[100:])) / np.max(np.abs(base[100:]))
    assert ratio == pytest.approx(1.0, abs=0.05)


def test_surface_signal_is_mean_acceleration_over_the_step(settled):
    model = settled
    model.reset()
    h = 1e-3
    v_start = model.surface_velocity
    for k in range(50):
        model.advance(k * h, h)
    # Summing step means times h recovers the band's velocity change exactly.
    model.reset()
    acc_sum = 0.0
    for k in range(50):
        model.advance(k * h, h)
        acc_sum += model.surface_acceleration * h
    assert acc_sum == pytest.approx(model.surface_velocity - v_start, abs=1e-12)


def test_frictionless_scene_skips_rotation():
    cfg = small_config(friction=0.0)
    assert not cfg.tangential
    model = SoilModel(cfg)
    for k in range(20):
        model.advance(k * 1e-3, 1e-3)
    assert np.all(model.system.omega == 0.0)


def test_presets_order_stiffness_and_settling_friction():
    dep = small_deposit()
    dense, loose = apply_preset(dep, "dense"), apply_preset(dep, "loose")
    assert dense.layers[0].k_n > loose.layers[0].k_n
    assert dense.settle_friction < loose.settle_friction


@pytest.mark.parametrize(
    ("make", "pattern"),
    [
        (lambda: Layer(radius_min_m=-0.01), r"^radius_min_m = -0.01 .* > 0"),
        (lambda: Layer(restitution=0.0), r"^restitution = 0.0 .* 0 < e_n <= 1"),
        (lambda: Layer(restitution=1.2), r"^restitution = 1.2 .* 0 < e_n <= 1"),
        (lambda: Layer(friction=-0.1), r"^friction = -0.1 .* >= 0"),
        (lambda: Deposit(width_m=0.01, layers=(Layer(),)), r"^width_m = 0.01 .* 2 grain diameters"),
        (
            lambda: Excitation(
                kind="record",
                record_time_s=(0.0, 0.1, 0.2),
                record_acceleration_m_s2=(0.0, float("nan"), 1.0),
            ),
            r"^record sample 1 = nan m/s2 is not allowed",
        ),
        (lambda: Excitation(kind="wobble"), r"^excitation_kind = 'wobble'"),
    ],
)
def test_bad_input_is_refused_with_name_value_and_range(make, pattern):
    with pytest.raises(ConfigError, match=pattern):
        make()


def test_step_above_stability_limit_is_refused_naming_the_limit(settled):
    dt = 1.5 * settled.stability_limit_s
    with pytest.raises(ConfigError, match=r"numerics.dt_s = .* stability limit .* s of this deposit"):
        SoilModel(small_config(numerics=Numerics(dt_s=dt)))


def test_nan_fmu_input_is_refused():
    model = SoilModel(small_config(excitation=Excitation(kind="input")))
    pattern = r"bedrock_acceleration_input = nan at t = 0 s .* \|a\| <= 10000 m/s2"
    with pytest.raises(ConfigError, match=pattern):
        model.advance(0.0, 1e-3, float("nan"))


@pytest.mark.parametrize("kind", [0, 1, 2])
def test_master_bedrock_twin_matches_the_soil_base(kind):
    # master/bedrock.py restates the soil base's closed forms so that a scene without soil
    # needs no physics package; both must give the same step-mean acceleration
    # (change of the base velocity over the step / h).
    from master.cosim.bedrock import Bedrock
    from soil_fmu import kernels as K

    name = {0: "displacement", 1: "velocity", 2: "acceleration"}[kind]
    amp, w, h = 4e-4, 2 * math.pi * 20.0, 1e-3
    for cycles in (0, 2):  # the paper's impulsive start, and a ramp over two cycles (0.1 s)
        bed = Bedrock({"kind": name, "amplitude": amp, "frequency_hz": 20.0, "ramp_cycles": cycles})
        for k in (0, 7, 123):
            t0, t1 = k * h, (k + 1) * h
            v0 = K.base_motion(kind, amp, w, cycles / 20.0, t0, np.zeros(3))[1]
            v1 = K.base_motion(kind, amp, w, cycles / 20.0, t1, np.zeros(3))[1]
            assert bed.mean_acceleration(t0, t1) == pytest.approx((v1 - v0) / h, rel=1e-12, abs=1e-12)
