"""The depth profile's measurements in the soil core: layer-interface probes.

Checked against Newton's second law for the whole column (the base force the grains exert is
an output of its own, not built from the probes), the rigid-body limit of slow shaking, and
the first-mode shape below the deposit's first resonance."""

import numpy as np
import pytest

from sandframe_common.errors import ConfigError
from soil_fmu.config import SoilConfig
from soil_fmu.model import SoilModel
from soil_fmu.system import SoilInstabilityError
from tests.deposits import Excitation, Outputs, small_config

H = 1e-3  # communication step [s]


def shaken(frequency_hz, amplitude=1.0, probes=True, n_layers=4):
    shake = Excitation(kind="acceleration", amplitude=amplitude, frequency_hz=frequency_hz, ramp_cycles=2)
    return SoilModel(small_config(outputs=Outputs(probes=probes), n_layers=n_layers, excitation=shake))


def record(model, n_steps):
    """Accelerations and displacements at bedrock, probes, surface band; the base force."""
    a, u, f = [], [], []
    for k in range(n_steps):
        model.advance(k * H, H)
        a.append([model.bedrock_acceleration, *model.probe_acceleration, model.surface_acceleration])
        u.append([model.bedrock_displacement, *model.probe_displacement, model.surface_displacement])
        f.append(model.base_force)
    return np.array(a), np.array(u), np.array(f)


def test_probes_sit_at_the_layer_interfaces_bottom_first():
    m = shaken(120.0)
    assert m.n_probes == 3
    z = np.r_[0.0, m.probe_height_m, m.surface_band_height_m]
    assert np.all(np.diff(z) > 0)
    thickness = m.deposit_height_m / 4
    np.testing.assert_allclose(m.probe_height_m, thickness * np.arange(1, 4), rtol=0.1)
    for k in range(1, 4):  # each band mixes the grains of the two layers it separates
        layers = set(m.system.mat[m.group == k].tolist())
        assert layers == {k - 1, k}


def test_the_probe_profile_carries_the_column_momentum():
    # Newton II for the column: base force - weight = sum m_i a_i. The probes sample a(z) at
    # five heights; hat-function weights of each grain's mass give the sum within the
    # quadrature error. Below the first resonance the profile varies threefold (120 Hz here),
    # so the base acceleration alone misses the momentum by half.
    m = shaken(120.0)
    mass, y = m.system.mass.copy(), m.system.pos[:, 1].copy()
    z = np.r_[0.0, m.probe_height_m, m.surface_band_height_m]
    weights = np.array([np.interp(y, z, np.eye(z.size)[j]) @ mass for j in range(z.size)])
    a, _, force = record(m, 300)
    total = mass.sum()
    steady = slice(100, None)
    momentum = (force - total * 9.81)[steady] / total
    from_probes = a[steady] @ weights / total
    rms = np.sqrt(np.mean(momentum**2))
    assert np.sqrt(np.mean((from_probes - momentum) ** 2)) < 0.02 * rms
    base_only = a[steady, 0] * weights.sum() / total
    assert np.sqrt(np.mean((base_only - momentum) ** 2)) > 0.3 * rms
    # the first-mode shape: amplitude rises from the base to the surface
    assert np.all(np.diff(np.abs(a[steady]).max(axis=0)) > 0)


def test_slow_shaking_moves_the_column_as_a_rigid_body_and_the_deepest_layer_strains_most():
    # 5 Hz is far below the first mode: every point follows the base; the dynamic strain is
    # quasi-static, carried by the weight above, so it grows with depth.
    m = shaken(5.0, amplitude=2.0)
    a, u, _ = record(m, 600)
    steady = slice(400, None)
    peaks = np.abs(a[steady]).max(axis=0)
    np.testing.assert_allclose(peaks, peaks[0], rtol=0.01)
    z = np.r_[0.0, m.probe_height_m, m.surface_band_height_m]
    strain = np.diff(u[steady], axis=1) / np.diff(z)
    peak_strain = np.abs(strain).max(axis=0)
    assert np.all(np.diff(peak_strain) < 0)
    assert 1e-7 < peak_strain[-1] and peak_strain[0] < 1e-3


def test_probe_outputs_survive_a_state_round_trip_and_a_refused_step():
    m = shaken(120.0)
    record(m, 20)
    state = m.get_state()
    before = m.probe_acceleration.copy(), m.probe_displacement.copy()
    record(m, 5)
    m.set_state(state)
    np.testing.assert_array_equal(m.probe_acceleration, before[0])
    np.testing.assert_array_equal(m.probe_displacement, before[1])
    # a probe that turns non-finite refuses the step and puts everything back
    m._inv_count[2] = np.nan
    with pytest.raises(SoilInstabilityError, match="non-finite output probe_acceleration"):
        m.advance(m.time_s, H)
    np.testing.assert_array_equal(m.probe_acceleration, before[0])
    np.testing.assert_array_equal(m.probe_displacement, before[1])
    assert (m.time_s, m.grain_steps) == (state["time_s"], state["grain_steps"])  # the clock too


def test_without_probes_the_model_keeps_no_probe_group():
    m = shaken(120.0, probes=False)
    assert m.n_probes == 0 and m.n_groups == 2  # the surface band and the base slip's grains
    assert m.probe_acceleration.size == 0 and m.probe_displacement.size == 0
    assert m.probe_acceleration_x.size == 0 and m.probe_displacement_x.size == 0


def test_more_interfaces_than_the_fmu_has_probe_outputs_is_refused_by_name():
    with pytest.raises(
        ConfigError, match=r"record_probes = true with n_layers = 11 .* expected n_layers <= 10"
    ):
        SoilConfig.from_parameters({"record_probes": True, "n_layers": 11})
    SoilConfig.from_parameters({"record_probes": False, "n_layers": 11})  # no probes: any layering
