"""The base moving horizontally (and in both axes): the grains' motion in the base's frame.

Checked against what must hold whatever the code: a frictionless flat base holds nothing
sideways; a rigid translation of base and grains is no load; the work of a held acceleration
is -a sum m dx (computed here from the positions, not from the kernel's own account); the
vertical run is the same deposit and the same bits with the horizontal machinery in place.
"""

import math

import numpy as np
import pytest

from soil_fmu.config import SoilConfig
from soil_fmu.model import SoilModel
from soil_fmu.packing import deposit_key
from tests.deposits import SMALL_SOIL

H = 1e-3


def model(**changes) -> SoilModel:
    return SoilModel(SoilConfig.from_parameters({**SMALL_SOIL, **changes}))


def relative_energy(m: SoilModel) -> float:
    """Kinetic (in the base's frame), gravitational and spring energy of the grains [J]."""
    s = m.system
    return s.kinetic_energy() + s.potential_energy() + s.elastic_energy()


def test_frictionless_flat_base_transmits_no_horizontal_motion():
    """Every grain's ground-frame velocity is the one it has on a base at rest (the settled
    deposit's residual creep), to round-off: the base slides under the grains."""
    laws = dict(friction=0.0, excitation_kind="none", base_contact="plane")
    m = model(x_excitation_kind="acceleration", x_amplitude=2.0, x_frequency_hz=15.0, **laws)
    still = model(**laws)
    assert m.base_contact == "plane" and m.n_fixed == 0
    rows = []
    for k in range(60):
        m.advance(k * H, H)
        still.advance(k * H, H)
        ground = m.system.vel[:, 0] + m.system.base_x[1]
        rows.append((np.abs(ground - still.system.vel[:, 0]).max(), m.base_velocity_x, m.base_slip_x,
                     m.base_displacement_x))  # fmt: skip
    rows = np.array(rows)
    assert np.abs(rows[:, 1]).max() > 1e-2  # the base moved
    # (round-off: the two runs' relative positions differ in their last bits, and a contact
    # network amplifies that; a base that held the grains would give them its own velocity)
    assert rows[:, 0].max() < 1e-6 * np.abs(rows[:, 1]).max()
    # the lowest grains' slip against the base is the base's displacement, less their creep
    np.testing.assert_allclose(rows[:, 2], -rows[:, 3], atol=1e-6 * np.abs(rows[:, 3]).max())


def test_rough_base_carries_the_motion_to_the_surface():
    """Below the column's first shear mode the whole column moves with the base."""
    m = model(excitation_kind="none", x_excitation_kind="acceleration", x_amplitude=0.5, x_frequency_hz=4.0,
              x_ramp_cycles=1)  # fmt: skip
    assert m.base_contact == "rough" and m.n_fixed > 0
    rows = []
    for k in range(250):
        m.advance(k * H, H)
        rows.append((m.surface_displacement_x, m.base_displacement_x, m.base_slip_x))
    rows = np.array(rows)
    peak_base = np.abs(rows[:, 1]).max()
    assert peak_base > 5e-4
    np.testing.assert_allclose(rows[:, 0], rows[:, 1], atol=0.05 * peak_base)
    # the lowest free grains ride on the fixed ones: they slip far less than the base moves
    assert np.abs(rows[:, 2]).max() < 0.01 * peak_base


def test_rigid_translation_of_base_and_grains_is_no_load():
    """Base and grains moving together at a constant velocity: the same contact forces, bit for bit,
    as the deposit at rest."""
    rest = model(excitation_kind="none", base_contact="rough")
    moving = model(excitation_kind="none", base_contact="rough", x_excitation_kind="input")
    s = moving.system
    s.base_x[1] = 0.3  # the base at 0.3 m/s, the grains with it (at rest in its frame)
    for k in range(40):
        rest.advance(k * H, H)
        moving.advance(k * H, H, bedrock_acceleration_x=0.0)
    np.testing.assert_array_equal(moving.system.force, rest.system.force)
    np.testing.assert_array_equal(moving.system.pos, rest.system.pos)
    band = moving.group == 0
    creep = float(np.mean(rest.system.vel[band, 0]))  # the settled deposit's residual motion
    assert moving.surface_velocity_x == pytest.approx(0.3 + creep, abs=1e-12)
    assert moving.base_displacement_x == pytest.approx(0.3 * 40 * H, rel=1e-9)


@pytest.mark.parametrize("conservative", [True, False])
def test_energy_balance_with_horizontal_input(conservative):
    """A held horizontal acceleration a does the work -a sum m dx on the grains (in the base's
    frame): without friction or dashpots the energy changes by exactly that (to the integrator's
    error), with them by less (they only dissipate)."""
    laws = dict(friction=0.0, restitution=1.0) if conservative else {}
    m = model(excitation_kind="none", x_excitation_kind="input", base_contact="rough", **laws)
    s = m.system
    a = 1.5  # m/s2, held
    x0 = s.pos[:, 0].copy()
    e0 = relative_energy(m)
    kernel_work = 0.0
    for k in range(150):
        m.advance(k * H, H, bedrock_acceleration_x=a)
        kernel_work += float(s.stats[9])  # STAT_FRAME_WORK
    work = -a * float(np.sum(s.mass * (s.pos[:, 0] - x0)))
    de = relative_energy(m) - e0
    assert work > 1e-5  # the grains lean downwind: the pseudo-force does positive work
    assert kernel_work == pytest.approx(work, rel=1e-6)
    if conservative:
        assert de == pytest.approx(work, rel=2e-3)
    else:
        assert de < work  # (the deposit may also creep down: de alone has no sign)


def test_vertical_and_horizontal_runs_share_one_deposit():
    vertical = model()
    horizontal = model(
        x_excitation_kind="acceleration", x_amplitude=0.5, x_frequency_hz=20.0, x_ramp_cycles=2
    )
    assert deposit_key(vertical.config.deposit) == deposit_key(horizontal.config.deposit)
    np.testing.assert_array_equal(vertical.system.pos, horizontal.system.pos)
    for k in range(30):
        horizontal.advance(k * H, H)
    again = model()
    np.testing.assert_array_equal(again.system.pos, vertical.system.pos)
    np.testing.assert_array_equal(again.system.vel, vertical.system.vel)


def test_vertical_run_keeps_its_bits_with_the_frame_off():
    """'none' horizontally on the plane: the frame is off and the kernel runs as before it (the
    same outputs as an explicit plane base; the plane is what 'auto' picks without x motion)."""
    a, b = model(), model(base_contact="plane", x_excitation_kind="none")
    assert a.system.frame_active == 0 and a.base_contact == "plane"
    for k in range(50):
        a.advance(k * H, H)
        b.advance(k * H, H)
        assert a.surface_acceleration == b.surface_acceleration
    assert a.surface_acceleration_x == 0.0 and a.base_slip_x == 0.0


def test_horizontal_outputs_roll_back_with_a_refused_step():
    m = model(excitation_kind="none", x_excitation_kind="input")
    m.advance(0.0, H, bedrock_acceleration_x=1.0)
    before = (m.surface_acceleration_x, m.base_velocity_x, m.system.base_x.copy())
    with pytest.raises(Exception, match="bedrock_acceleration_x"):
        m.advance(H, H, bedrock_acceleration_x=math.nan)
    assert (m.surface_acceleration_x, m.base_velocity_x) == before[:2]
    np.testing.assert_array_equal(m.system.base_x, before[2])


def test_bad_horizontal_parameters_are_refused_by_name():
    from sandframe_common.errors import ConfigError

    with pytest.raises(ConfigError, match="x_excitation_kind"):
        SoilConfig.from_parameters({**SMALL_SOIL, "x_excitation_kind": "sideways"})
    with pytest.raises(ConfigError, match="x_amplitude"):
        SoilConfig.from_parameters({**SMALL_SOIL, "x_excitation_kind": "acceleration", "x_amplitude": 1e9})
    with pytest.raises(ConfigError, match="base_contact"):
        SoilConfig.from_parameters({**SMALL_SOIL, "base_contact": "glued"})


def test_a_two_component_record_drives_each_axis_with_its_own_file(tmp_path):
    """The horizontal and vertical files of one record: each axis's base takes its own file's step
    means, as a structure on bedrock would (sandframe_common.records)."""
    from sandframe_common.records import record_mean_acceleration

    t = np.arange(0.0, 0.2001, 0.005)
    ax, ay = 0.8 * np.sin(2 * np.pi * 15.0 * t), 0.3 * np.sin(2 * np.pi * 25.0 * t)
    for name, a in (("h.csv", ax), ("v.csv", ay)):
        (tmp_path / name).write_text("".join(f"{x:.6f},{y:.9f}\n" for x, y in zip(t, a, strict=True)))
    m = model(excitation_kind="record", record_file=str(tmp_path / "v.csv"), x_excitation_kind="record",
              x_record_file=str(tmp_path / "h.csv"))  # fmt: skip
    assert m.base_contact == "rough"
    for k in range(150):
        m.advance(k * H, H)
        want_x = record_mean_acceleration(t, ax, k * H, (k + 1) * H)
        want_y = record_mean_acceleration(t, ay, k * H, (k + 1) * H)
        assert m.base_acceleration_x == pytest.approx(want_x, abs=1e-9)
        assert m.bedrock_acceleration == pytest.approx(want_y, abs=1e-9)
    assert abs(m.surface_acceleration_x) > 0 and abs(m.surface_acceleration) > 0
