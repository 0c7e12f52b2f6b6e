"""The settled, shaken deposit (SoilModel): statics, signals, refusals, caching."""

import math

import numpy as np
import pytest

from sandframe_common.errors import ConfigError
from soil_fmu.config import Deposit, Excitation, Layer, Numerics, apply_preset
from soil_fmu.model import SoilModel
from tests.deposits import SMALL_SOIL, small_config, small_deposit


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
    expected = min(Numerics().dt_fraction * tc, 0.5 * settled.stability_limit_s)
    assert settled.dt_s == pytest.approx(expected, rel=1e-12)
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


def test_surface_signal_is_the_bands_mean_velocity_change_over_the_step(settled):
    # Independent of the model's group kernel: the band's grains are the ones whose top lies
    # within surface_band_diameters mean diameters of the settled surface; their mean vertical
    # velocity, read from the grain arrays with numpy before and after each step, gives the
    # step-mean acceleration (v_end - v_start) / h, and the band's mean height the displacement.
    model = settled
    model.reset()
    s, h = model.system, 1e-3
    band = model.group == 0
    assert 10 < band.sum() < s.n // 2  # a band, not the whole deposit
    y0 = s.pos[band, 1].mean()
    moved = 0.0
    for k in range(60):
        v_start = s.vel[band, 1].mean()
        model.advance(k * h, h)
        expected = (s.vel[band, 1].mean() - v_start) / h
        assert model.surface_acceleration == pytest.approx(expected, rel=1e-9, abs=1e-9)
        assert model.surface_displacement == pytest.approx(s.pos[band, 1].mean() - y0, rel=1e-9, abs=1e-15)
        moved = max(moved, abs(model.surface_acceleration))
    assert moved > 1.0  # the 20 Hz base shakes the band: the comparison is not of zeros [m/s2]


def test_frictionless_scene_skips_rotation():
    cfg = small_config(friction=0.0)
    assert not cfg.tangential
    model = SoilModel(cfg)
    for k in range(20):
        model.advance(k * 1e-3, 1e-3)
    assert np.all(model.system.omega == 0.0)


def test_presets_are_preparations_of_one_sand():
    """The presets differ in how the sand was poured (settled with 0, 0.5 and 0.8 x the friction it
    is shaken with), never in its contacts."""
    dep = small_deposit()
    dense, medium, loose = (apply_preset(dep, p) for p in ("dense", "medium", "loose"))
    assert dense.layers == medium.layers == loose.layers == dep.layers
    mu = dep.layers[0].friction
    assert (dense.settle_friction, medium.settle_friction, loose.settle_friction) == (0.0, 0.5 * mu, 0.8 * mu)
    rough = apply_preset(small_deposit(friction=0.8), "loose")
    assert rough.settle_friction == pytest.approx(0.64)  # a rougher sand pours looser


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
    # master/cosim/bedrock.py drives a structure without soil from the closed forms the soil
    # kernel compiles (sandframe_common.motion); both must give the same step-mean
    # acceleration (change of the base velocity over the step / h).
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


def test_soil_refuses_non_finite_input_and_keeps_its_state():
    from soil_fmu.config import SoilConfig
    from soil_fmu.model import SoilModel

    model = SoilModel(SoilConfig.from_parameters({**SMALL_SOIL, "excitation_kind": "input"}))
    model.advance(0.0, 1e-3, 1.0)
    before = model.system.pos.copy()
    with pytest.raises(ConfigError, match=r"bedrock_acceleration_input = 1e\+308 at t = 0.001 s"):
        model.advance(1e-3, 1e-3, 1e308)
    np.testing.assert_array_equal(model.system.pos, before)


def test_zero_gravity_is_refused_with_its_range():
    from soil_fmu.config import SoilConfig

    with pytest.raises(ConfigError, match=r"^gravity_m_s2 = 0.0 is not allowed: .*\(0, 100\] m/s2"):
        SoilConfig.from_parameters({**SMALL_SOIL, "gravity_m_s2": 0.0})


def test_refused_soil_step_is_undone_and_can_be_retried():
    from soil_fmu.config import SoilConfig
    from soil_fmu.model import SoilModel

    cfg = SoilConfig.from_parameters({**SMALL_SOIL, "excitation_kind": "input"})
    ref, retried = SoilModel(cfg), SoilModel(cfg)
    for k in range(5):
        ref.advance(k * 1e-3, 1e-3, 2.0)
        if k == 3:
            with pytest.raises(ConfigError):
                retried.advance(k * 1e-3, 1e-3, math.inf)
        retried.advance(k * 1e-3, 1e-3, 2.0)
    # The same deterministic arithmetic from a restored state: bit-identical.
    np.testing.assert_array_equal(retried.system.pos, ref.system.pos)
    assert retried.surface_acceleration == ref.surface_acceleration


def test_a_restored_state_recomputes_the_pair_coefficients():
    """The pair coefficients are derived data: a state does not carry them, and one that does
    (FMU state bytes of an earlier version, whose fourth column meant mu, not mu / k_s) is
    restored to the same continuation, bit for bit."""
    from soil_fmu.config import SoilConfig
    from soil_fmu.model import SoilModel

    cfg = SoilConfig.from_parameters({**SMALL_SOIL, "excitation_kind": "input"})
    ref, restored = SoilModel(cfg), SoilModel(cfg)
    ref.advance(0.0, 1e-3, 2.0)
    restored.advance(0.0, 1e-3, 2.0)
    state = restored.get_state()
    assert "nb_coef" not in state
    m = int(state["nb_start"][-1])
    state["nb_coef"] = np.full((m, 4), 0.5)  # an older state's column of mu
    restored.system.nb_coef[int(restored.system.current[0])][:] = 7.0  # and garbage in place
    restored.set_state(state)
    for k in range(1, 4):
        ref.advance(k * 1e-3, 1e-3, 2.0)
        restored.advance(k * 1e-3, 1e-3, 2.0)
    np.testing.assert_array_equal(restored.system.pos, ref.system.pos)
    assert restored.surface_acceleration == ref.surface_acceleration


def test_ten_million_grains_are_refused_at_once():
    from soil_fmu.config import SoilConfig

    with pytest.raises(ConfigError, match=r"n_grains = 10000000 .* max_grains = 200000"):
        SoilConfig.from_parameters({"n_grains": 10_000_000})


def test_step_statistics_survive_a_neighbour_buffer_overflow():
    from soil_fmu.config import SoilConfig
    from soil_fmu.model import SoilModel

    cfg = SoilConfig.from_parameters({**SMALL_SOIL, "amplitude": 2e-3, "frequency_hz": 10.0})
    plain, tight = SoilModel(cfg), SoilModel(cfg)
    s = tight.system
    # The kernel may use only fewer list entries than it has now: the next rebuild overflows
    # (a capacity of exactly the live count overflowed only when the shaking happened to add
    # pairs before the next rebuild - round-off of the contact law decided it), the Python
    # layer grows the buffers and the kernel resumes mid-step.
    s.capacity = int(s.live()[0][-1]) - 20
    for k in range(40):
        plain.advance(k * 1e-3, 1e-3)
        cap = s.capacity
        tight.advance(k * 1e-3, 1e-3)
        # Same trajectory (the overflow undoes its drift; velocities then differ at 1e-15,
        # which the granular chaos amplifies later), so the same statistics for this step.
        assert tight.base_force == pytest.approx(plain.base_force, rel=1e-9)
        assert tight.max_overlap_ratio == pytest.approx(plain.max_overlap_ratio, rel=1e-9)
        if s.capacity > cap:
            break  # the overflow step was checked: it covered all of its sub-steps
    else:
        pytest.fail("no neighbour-buffer overflow happened")


def test_a_communication_step_of_a_million_dem_steps_is_refused_before_any_work(settled):
    # A soil doStep of 100 s ran 1.9e7 DEM steps with no cap (the frame caps at 1e5).
    with pytest.raises(
        ConfigError, match=r"h = 100 s is not allowed: .* DEM steps .* expected at most 1e\+06"
    ):
        settled.advance(0.0, 100.0)


def test_the_sharp_stability_limit_holds_on_a_settled_deposit_and_is_not_far_below_the_truth():
    """The Lanczos limit on a settled, damped, frictional deposit: 0.9 x runs 200 ms at rest
    with the overlaps of the settled state; 2.5 x (measured: unstable from 1.7-1.85 x, the
    damping and the base-proximity springs keep the limit conservative) is caught. The
    Gershgorin bound, which used to be the limit, is 1.5x lower."""
    from soil_fmu.config import Excitation, Numerics
    from soil_fmu.model import SoilModel
    from soil_fmu.system import SoilInstabilityError
    from tests.deposits import small_config

    rest = Excitation(kind="none")
    lim = SoilModel(small_config(excitation=rest)).stability_limit_s
    stable = SoilModel(small_config(excitation=rest, numerics=Numerics(dt_s=0.9 * lim, allow_unstable=True)))
    assert stable.system.stability_bound_gershgorin() < lim / 1.4
    overlap0 = None
    for k in range(200):
        stable.advance(k * 1e-3, 1e-3)
        overlap0 = overlap0 or stable.max_overlap_ratio
    assert stable.max_overlap_ratio < 1.5 * overlap0
    unstable = SoilModel(
        small_config(excitation=rest, numerics=Numerics(dt_s=2.5 * lim, allow_unstable=True))
    )
    with pytest.raises(SoilInstabilityError):
        for k in range(200):
            unstable.advance(k * 1e-3, 1e-3)


def test_the_stability_limit_is_the_same_bits_call_after_call():
    # ARPACK draws its start vector from a generator each call advances: the limit (the step,
    # where it binds) came out different in its last digits with what ran before in the process.
    from soil_fmu.model import SoilModel
    from tests.deposits import small_config

    s = SoilModel(small_config()).system
    assert 3 * s.n > 60  # the Lanczos path, not the dense one
    first = s.stability_limit()
    assert [s.stability_limit() for _ in range(4)] == [first] * 4
