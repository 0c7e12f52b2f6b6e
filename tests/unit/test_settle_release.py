"""A settled deposit is at rest as a run starts it (soil_fmu.packing.release_check): frictional
settling pauses between avalanches, and a pause is not a deposit."""

from dataclasses import replace

import numpy as np
import pytest

from soil_fmu import kernels as K
from soil_fmu import packing
from tests.deposits import small_deposit


def released_motion(sys_, seconds, dt):
    """Farthest grain travel [m] and largest kinetic energy [J] over ``seconds`` at rest
    without local damping, from zero velocities (how a run starts the deposit)."""
    sys_.vel[:] = 0.0
    sys_.omega[:] = 0.0
    start = sys_.pos.copy()
    ke = 0.0
    for _ in range(round(seconds / 0.01)):
        sys_.run(round(0.01 / dt), 0.0, dt, K.MOTION_CONSTANT_ACCELERATION)
        ke = max(ke, sys_.kinetic_energy())
    d = sys_.pos - start
    d[:, 0] -= sys_.width * np.round(d[:, 0] / sys_.width)
    return float(np.max(np.hypot(d[:, 0], d[:, 1]))), ke


@pytest.fixture(scope="module")
def frictional():
    """The small deposit settled with friction 0.8, the first of seeds 1-5 whose energy test
    stopped in a pause between avalanches (which seeds do is chaos: any change of round-off
    moves it; at friction 0.8 most do, at 0.5 one in five)."""
    for seed in range(1, 6):
        dep = replace(small_deposit(), settle_friction=0.8, seed=seed)
        sys_ = packing.settle(dep)
        if sys_.settle_releases >= 1:
            break
    dt = packing.SETTLE_NUMERICS.dt_fraction * packing.contact_period(sys_.mass, sys_.kn)
    return sys_, dt


def test_a_frictional_settling_is_released_until_it_stays_put(frictional):
    sys_, dt = frictional
    assert sys_.settle_releases >= 1  # the energy test alone stopped in a pause
    # Three times the check's window at rest: no grain travels a hundredth of a radius.
    moved, ke = released_motion(sys_, 3 * packing.RELEASE_CHECK_S, dt)
    scale = float(np.sum(sys_.mass * 9.81 * sys_.radius))
    assert moved < packing.RELEASE_MAX_MOVE * float(np.mean(sys_.radius))
    assert ke < 1e-6 * scale


def test_a_deposit_that_passes_at_once_is_the_deposit_as_it_settled():
    # Frictionless settling has no arches to fall: the check restores the settled state, so
    # the deposit is the one the energy test alone gave, bit for bit.
    dep = small_deposit()
    sys_ = packing.settle(dep)
    assert sys_.settle_releases == 0
    held = sys_.new_state()
    before = sys_.pos.copy()
    at_rest, moved = packing.release_check(sys_, 0.0, 1e-5, held)
    assert at_rest and 0.0 < moved < packing.RELEASE_MAX_MOVE * float(np.mean(sys_.radius))
    np.testing.assert_array_equal(sys_.pos, before)


def test_one_thread_two_threads_or_automatic_settle_the_same_deposit(monkeypatch):
    """From CHUNKED_MIN_GRAINS grains settling sums the force pass in FORCE_CHUNKS chunks
    whoever runs them: the cached deposit does not depend on the cores a run found free.
    (The rule lowered to the small deposit's 240 grains, so that it settles in seconds.)"""
    monkeypatch.setattr(packing, "CHUNKED_MIN_GRAINS", 100)
    dep = small_deposit()
    runs = [packing.settle(dep, threads=k) for k in (1, 2, 0)]
    assert runs[0].chunks == packing.FORCE_CHUNKS
    for other in runs[1:]:
        np.testing.assert_array_equal(other.pos, runs[0].pos)
        assert other.settle_time_s == runs[0].settle_time_s


def test_settling_progress_names_the_end_condition(capsys):
    """A ratio below the threshold that settles on puzzled a user: the line says both conditions."""
    from soil_fmu.slave import SettleProgress

    progress = SettleProgress("soil", 1e-7)
    progress.last -= 10.0  # a line is due
    progress(13.3, 2.7e-8)
    line = capsys.readouterr().err
    assert "kinetic energy ratio 2.7e-08 (done below 1e-07 and at rest when released)" in line
