"""The grains' numbering is not physics: the same deposit numbered in another order gives the same
forces, and the same motion, to round-off. A spatial reorder of the grains (issue 17's lever)
would rest on this; the contact pass sums a grain's pairs in list order, so only round-off may
change."""

import numpy as np

from soil_fmu import kernels as K
from soil_fmu.model import SoilModel
from soil_fmu.system import GrainSystem
from tests.deposits import small_config


def permuted(s: GrainSystem, perm: np.ndarray) -> GrainSystem:
    """A copy of ``s`` whose grain k is grain perm[k] of ``s`` (contact history not carried)."""
    c = GrainSystem(s.pos[perm], s.radius[perm], s.mass[perm], s.inertia[perm], s.mat[perm], s.tables(),
                    s.width, s.gravity, s.skin, s.tangential, s.rolling)  # fmt: skip
    c.vel[:] = s.vel[perm]
    c.omega[:] = s.omega[perm]
    c.base[:] = s.base
    c.chooser = None
    return c


def shaken(s: GrainSystem, dt: float, steps: int, t0: float = 0.0) -> None:
    s.run(steps, t0, dt, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, 2 * np.pi * 20.0)


def test_a_permuted_deposit_gives_the_permuted_forces_and_motion():
    m = SoilModel(small_config())  # the settled frictional deposit
    s = m.system
    s.set_threads(1)
    s.chooser = None
    perm = np.random.default_rng(7).permutation(s.n)
    c = permuted(s, perm)
    s.rebuild()  # both from an empty contact history
    s.wall_hist[:] = 0.0
    fa = s.compute_forces(m.dt_s)
    fb = c.compute_forces(m.dt_s)
    scale = np.abs(s.force).max()
    assert scale > 0.0 and fa[K.FORCE_CONTACTS] == fb[K.FORCE_CONTACTS] > s.n  # a packed deposit
    np.testing.assert_allclose(c.force, s.force[perm], rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(c.torque, s.torque[perm], rtol=0, atol=1e-12 * scale * s.radius.max())
    assert np.isclose(fb[K.FORCE_BASE_FORCE], fa[K.FORCE_BASE_FORCE], rtol=1e-12, atol=0)
    assert s.tangential  # friction and spins are part of the test
    # Shaken together for 300 steps, friction and spins on: the same motion to round-off (the
    # granular chaos amplifies round-off, but not to a visible size in 300 steps).
    shaken(s, m.dt_s, 300)
    shaken(c, m.dt_s, 300)
    r = s.radius.min()
    assert np.abs(s.vel).max() > 0.0 and np.abs(s.omega).max() > 0.0
    np.testing.assert_allclose(c.pos, s.pos[perm], rtol=0, atol=1e-9 * r)
    np.testing.assert_allclose(c.vel, s.vel[perm], rtol=0, atol=1e-9 * np.abs(s.vel).max())
    np.testing.assert_allclose(c.omega, s.omega[perm], rtol=0, atol=1e-9 * np.abs(s.omega).max())
