"""DEM dynamics against analytic references: energy, a grain chain, sliding friction."""

import math

import numpy as np
import pytest

from soil_fmu import kernels as K
from soil_fmu.system import SoilInstabilityError

from .dem_helpers import layer, system

R = 0.01
M = 4.0 / 3.0 * math.pi * R**3 * 2600.0
KN = 1.2e6
CONST = K.MOTION_CONSTANT_ACCELERATION


def gas(n=60, e=1.0, seed=4):
    rng = np.random.default_rng(seed)
    side = int(math.ceil(math.sqrt(n)))
    xs, ys = np.meshgrid(np.arange(side), np.arange(side))
    pos = np.column_stack([xs.ravel(), ys.ravel()])[:n] * 2.6 * R + np.array([1.5 * R, 3 * R])
    sys_ = system(pos, np.full(n, R), lay=layer(restitution=e), width=side * 2.6 * R)
    sys_.vel[:] = rng.normal(0, 0.3, (n, 2))
    return sys_


def test_undamped_frictionless_energy_is_conserved_over_1e5_steps():
    sys_ = gas()
    dt = 0.02 * 2 * math.pi * math.sqrt(M / 2 / KN)
    sys_.compute_forces(dt)
    e0 = sys_.kinetic_energy() + sys_.elastic_energy()
    energies = []
    for k in range(100):
        sys_.run(1000, k * 1000 * dt, dt, CONST)
        energies.append(sys_.kinetic_energy() + sys_.elastic_energy())
    drift = np.max(np.abs(np.array(energies) / e0 - 1.0))
    # Velocity Verlet: bounded O((w dt)^2) energy error, no secular drift; at dt = T_c/50
    # (w dt = 0.18 for a pair) the measured bound is below 1e-3. Many collisions happened.
    assert drift < 1e-3
    assert sys_.stats[3] > 0  # neighbour lists were rebuilt along the way


def test_damping_only_removes_energy():
    sys_ = gas(e=0.5)
    dt = 0.02 * 2 * math.pi * math.sqrt(M / 2 / KN)
    sys_.compute_forces(dt)
    energies = [sys_.kinetic_energy() + sys_.elastic_energy()]
    for k in range(50):
        sys_.run(1000, k * 1000 * dt, dt, CONST)
        energies.append(sys_.kinetic_energy() + sys_.elastic_energy())
    energies = np.array(energies)
    # Sampled every 1000 steps: each sample below the last, up to the Verlet shadow-energy
    # wobble (< 1e-3 of the energy, from the conservative test above).
    assert np.all(np.diff(energies) < 1e-3 * energies[0])
    assert energies[-1] < 0.5 * energies[0]


def chain(n, e=1.0, gravity=9.81):
    """n equal grains stacked on the base at their static equilibrium (overlaps (n-i) m g / k)."""
    y = np.empty(n)
    load = np.arange(n, 0, -1) * M * gravity
    y[0] = R - load[0] / KN
    for i in range(1, n):
        y[i] = y[i - 1] + 2 * R - load[i] / KN
    pos = np.column_stack([np.full(n, 0.05), y])
    return system(pos, np.full(n, R), lay=layer(restitution=e), width=0.1, gravity=gravity)


def chain_frequency(mode, n):
    # Fixed-free chain of n masses m and n springs k: w_k = 2 sqrt(k/m) sin((2k-1) pi / (2(2n+1))).
    return 2 * math.sqrt(KN / M) * math.sin((2 * mode - 1) * math.pi / (2 * (2 * n + 1))) / (2 * math.pi)


@pytest.mark.parametrize("mode", [1, 2, 3])
def test_grain_chain_natural_frequencies(mode):
    n = 10
    sys_ = chain(n)
    y0 = sys_.pos[:, 1].copy()
    i = np.arange(1, n + 1)
    shape = np.sin((2 * mode - 1) * math.pi * i / (2 * n + 1))  # fixed-free mode shape
    sys_.vel[:, 1] = 1e-4 * shape  # small: every contact stays closed
    f = chain_frequency(mode, n)
    dt = 1.0 / f / 2000
    sys_.compute_forces(dt)
    top = []
    steps = 20 * 2000
    for k in range(0, steps, 20):
        sys_.run(20, k * dt, dt, CONST)
        top.append(sys_.pos[-1, 1] - y0[-1])
    top = np.array(top)
    crossings = np.flatnonzero((top[:-1] < 0) & (top[1:] >= 0))
    period = (crossings[-1] - crossings[0]) * 20 * dt / (crossings.size - 1)
    # Verlet's period error is (w dt)^2/24 ~ 4e-7 here; zero-crossing timing to 20 dt over
    # ~19 periods gives ~5e-4.
    assert 1.0 / period == pytest.approx(f, rel=1e-3)


def test_sliding_grain_decelerates_at_mu_g():
    mu, g = 0.4, 9.81
    sys_ = system([[0.5, R - M * g / KN]], [R], lay=layer(friction=mu), gravity=g)
    sys_.vel[0] = (1.0, 0.0)
    dt = 2e-6
    sys_.compute_forces(dt)
    sys_.run(500, 0.0, dt, CONST)  # let the tangential spring reach the Coulomb cap
    v1 = sys_.vel[0, 0]
    sys_.run(10000, 500 * dt, dt, CONST)
    v2 = sys_.vel[0, 0]
    decel = (v1 - v2) / (10000 * dt)
    # Still sliding (v > omega r), so the friction force is mu m g: deceleration mu g.
    assert v2 > -sys_.omega[0] * R
    assert decel == pytest.approx(mu * g, rel=2e-3)
    # Spin-up from the same force: domega/dt = mu m g r / I (sphere I = 0.4 m r^2).
    assert -sys_.omega[0] / (10500 * dt) == pytest.approx(mu * g * R / (0.4 * R**2), rel=0.05)


def test_frictionless_run_skips_rotation_work():
    sys_ = gas()
    assert not sys_.tangential
    sys_.omega[:] = 0.0
    dt = 1e-6
    sys_.compute_forces(dt)
    sys_.run(2000, 0.0, dt, CONST)
    assert np.all(sys_.omega == 0.0)
    assert np.all(sys_.live()[2] == 0.0)  # no tangential history was ever written


def chain_limit_case(factor, e=1.0):
    n = 10
    sys_ = chain(n, e=e)
    sys_.vel[:, 1] = 1e-5
    limit = sys_.stability_limit()
    dt = factor * limit
    sys_.compute_forces(dt)
    return sys_, dt, limit


def test_stability_limit_of_chain_is_the_verlet_bound():
    # The fixed-free chain's highest mode, w_n = 2 sqrt(k/m) sin((2n - 1) pi / (2 (2n + 1))),
    # gives the Verlet limit 2 / w_n exactly; Gershgorin bounds it by sqrt(m/k) (lambda <= 4 k/m).
    sys_, _, limit = chain_limit_case(1.0)
    w_max = 2 * math.pi * chain_frequency(10, 10)
    assert limit == pytest.approx(2 / w_max, rel=1e-9)
    assert sys_.stability_bound_gershgorin() == pytest.approx(math.sqrt(M / KN), rel=1e-12)
    assert limit > sys_.stability_bound_gershgorin()


def test_step_at_0_9_of_limit_runs_bounded():
    sys_, dt, _ = chain_limit_case(0.9)
    y0 = sys_.pos[:, 1].copy()
    sys_.run(20000, 0.0, dt, CONST)
    assert np.max(np.abs(sys_.pos[:, 1] - y0)) < 1e-5


def test_step_at_1_1_of_limit_is_detected_and_stopped():
    sys_, dt, _ = chain_limit_case(1.1)
    with pytest.raises(SoilInstabilityError, match=r"unstable (at|between) t = "):
        sys_.run(20000, 0.0, dt, CONST)
    assert np.all(np.isfinite(sys_.pos))
