"""Deposit generation and settling, cached on disk by the generation parameters.

Grains are drawn layer by layer (bottom layer first) with radii uniform in
[radius_min, radius_max], placed without overlap on a loose jittered lattice, then
settled under gravity with the layers' contact law, the preset's settling friction
and Cundall's local non-viscous damping (alpha = 0.3) that only speeds settling up. Settling ends when the
kinetic energy is below ``settle_ke_ratio`` x sum(m g r), at least 0.2 s has passed, and the
deposit, released (no local damping, velocities zeroed), stays put for RELEASE_CHECK_S. A
frictionless deposit, once collapsed, is relaxed the rest of the way by FIRE (kernels.fire_steps)
and must also hold every grain's net force below FIRE_RESIDUAL of its weight.
The same parameters and seed give the same deposit; the settled state is stored as
``<cache>/deposit-<hash>.npz`` (cache: $SANDFRAME_CACHE or ~/.cache/sandframe).
"""

import dataclasses
import functools
import hashlib
import json
import math
from pathlib import Path

import numpy as np

from sandframe_common.atomic import atomic_write
from sandframe_common.bootstrap import cache_root
from sandframe_common.errors import ConfigError, SimulationError, warn

from . import kernels as K
from .config import Deposit, Numerics
from .system import KERNEL_CALL_GRAIN_STEPS, GrainSystem, pair_tables
from .threads import CHUNKED_MIN_GRAINS, FORCE_CHUNKS

# 3: the release check (a deposit that moves when released settles on); 4: settling at
# dt_fraction 0.05 (from 0.02), deposits of CHUNKED_MIN_GRAINS or more in the two-chunk force
# pass (so one thread or two give the same deposit, and settling may use the second core);
# 5: v4's recipe, the contact pass's round-off changed (the minimum image by a branch). Any edit
# that changes a settling's round-off changes its deposit (chaos), so a cache made by the old
# code must not pass for this code's (seen: the C-host test ran the FMU on a stale one): the key
# also holds a hash of the settling code itself (settling_code_hash), so no edit can forget it.
# Bump this for a change of recipe. 6: a frictionless settling ends in FIRE (FIRE_FROM_KE).
PACKING_VERSION = "6"
# The code a settling runs: the kernels (and the base motion they compile), the grain system, this.
SETTLING_SOURCES = ("kernels.py", "system.py", "packing.py", "threads.py")
SETTLE_LOCAL_DAMPING = 0.3  # Cundall's non-viscous damping coefficient, settling only
# Settling's own step and skin, fixed (not the run's): a run's dt_fraction ladder must shake the
# same deposit. A change here changes every deposit: bump PACKING_VERSION with it.
# Why 0.05: 2.5x fewer steps; on the paper's dense deposit the 8 seeds' packing fraction,
# coordination and height stay within sampling noise of 0.02's (docs/model.md, "Settling").
SETTLE_NUMERICS = Numerics(dt_fraction=0.05, skin_ratio=0.3)
SETTLE_MAX_TIME_S = 30.0
# A settled deposit is released (velocities zeroed, no local damping, as a run starts it) for
# this long and must not move a grain farther than RELEASE_MAX_MOVE mean radii: else it was a
# pause between avalanches, and settling goes on (see release_check).
RELEASE_CHECK_S = 0.1
RELEASE_MAX_MOVE = 0.01
# A frictionless deposit (the dense preset) is relaxed by FIRE (kernels.fire_steps) once it has
# collapsed - its kinetic energy below FIRE_FROM_KE x sum(m g r) after 0.2 s - until the net force
# on every grain is below FIRE_RESIDUAL of its weight (and the energy and release tests pass):
# a residual eps g moves a grain 0.05 eps m in the release check's 0.1 s, far under its limit.
FIRE_FROM_KE = 1e-3
FIRE_RESIDUAL = 1e-4
FIRE_DT_MAX = 2.0  # FIRE's largest step, of the settling step (about half the stability limit)
FIRE_DT_MIN = 0.02  # FIRE's smallest step, of the settling step


def cache_dir() -> Path:
    """The deposit cache: $SANDFRAME_CACHE or ~/.cache/sandframe (the bootstrap's folder)."""
    return cache_root()


@functools.cache
def settling_code_hash() -> str:
    """A hash of the source files a settling runs (SETTLING_SOURCES and the base motion): any
    edit of them settles every deposit again (a comment too: cheaper than a stale deposit)."""
    from sandframe_common import motion

    h = hashlib.sha256()
    for path in [Path(__file__).with_name(name) for name in SETTLING_SOURCES] + [Path(motion.__file__)]:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def deposit_key(deposit: Deposit) -> str:
    """Cache key of a deposit: a hash of its generation parameters, PACKING_VERSION and the
    settling code (settling_code_hash)."""
    fields = dataclasses.asdict(deposit)
    fields["_version"] = PACKING_VERSION
    fields["_code"] = settling_code_hash()
    blob = json.dumps(fields, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:20]


def grain_mass(deposit: Deposit, radius, density):
    """Mass and moment of inertia of each grain for the deposit's mass model."""
    if deposit.mass_model == "sphere":
        mass = 4.0 / 3.0 * math.pi * radius**3 * density
        return mass, 0.4 * mass * radius**2
    mass = math.pi * radius**2 * deposit.disk_thickness_m * density
    return mass, 0.5 * mass * radius**2


def initial_grains(deposit: Deposit):
    """Radii, layer index and non-overlapping start positions (n, 2)."""
    rng = np.random.default_rng(deposit.seed)
    radius, mat, density = [], [], []
    for k, layer in enumerate(deposit.layers):
        radius.append(rng.uniform(layer.radius_min_m, layer.radius_max_m, layer.n_grains))
        mat.append(np.full(layer.n_grains, k))
        density.append(np.full(layer.n_grains, layer.density_kg_m3))
    radius = np.concatenate(radius)
    mat = np.concatenate(mat)
    density = np.concatenate(density)
    pos = np.empty((radius.size, 2))
    y = 0.0
    i = 0
    for layer in deposit.layers:
        spacing = 2.0 * layer.radius_max_m * 1.02
        per_row = max(1, int(deposit.width_m / spacing))
        dx = deposit.width_m / per_row
        if dx < spacing:
            raise ConfigError(
                f"deposit.width_m = {deposit.width_m} is not allowed: expected at least one "
                f"grain diameter ({spacing:.4g} m) of layer grains"
            )
        for q in range(layer.n_grains):
            col = q % per_row
            if col == 0:
                y += spacing
            jitter = (dx - 2.0 * radius[i]) * (rng.uniform() - 0.5) * 0.9
            pos[i] = ((col + 0.5) * dx + jitter, y)
            i += 1
    return pos, radius, mat, density


def release_check(sys_: GrainSystem, t: float, dt: float, held: dict) -> tuple[bool, float]:
    """(at rest, how far [m] the farthest grain moved) when the deposit, its velocities zeroed as a run
    starts it, is left for RELEASE_CHECK_S without the settling's local damping. On return the
    system is back where it was (``held``: the buffers of the saved state) when nothing moved,
    and released (the grains where the check left them, at rest again) when it did.

    Why: settling stops on a low kinetic energy, and a frictional packing's settling is
    intermittent - it pauses between avalanches. A pause passed the energy test, and the
    paper's 4000-grain deposit settled with friction 0.5 then sank 37 mm in its first 0.5 s at
    rest (seed 6), so every member of a study built on it measured a collapse, not a column."""
    sys_.save_state(held)
    sys_.vel[:] = 0.0
    sys_.omega[:] = 0.0
    start = sys_.pos.copy()
    sys_.run(max(1, round(RELEASE_CHECK_S / dt)), t, dt, K.MOTION_CONSTANT_ACCELERATION)
    d = sys_.pos - start
    d[:, 0] -= sys_.width * np.round(d[:, 0] / sys_.width)
    moved = float(np.max(np.hypot(d[:, 0], d[:, 1])))
    at_rest = moved <= RELEASE_MAX_MOVE * float(np.mean(sys_.radius))
    if at_rest:
        sys_.restore_state(held)
    sys_.vel[:] = 0.0
    sys_.omega[:] = 0.0
    return at_rest, moved


def settle(deposit: Deposit, progress=None, threads: int = 0) -> GrainSystem:
    """Generate the deposit's grains and settle them under gravity (see the module docstring).
    ``threads``: the force pass's (0 automatic, soil_fmu.threads); the deposit is the same
    whichever (a fixed chunk count: FORCE_CHUNKS from CHUNKED_MIN_GRAINS grains, else one)."""
    pos, radius, mat, density = initial_grains(deposit)
    mass, inertia = grain_mass(deposit, radius, density)
    tables = pair_tables(deposit.layers, friction_override=deposit.settle_friction)
    tangential = deposit.settle_friction > 0.0
    skin = SETTLE_NUMERICS.skin_ratio * float(np.mean(radius))
    sys_ = GrainSystem(
        pos,
        radius,
        mass,
        inertia,
        mat,
        tables,
        deposit.width_m,
        deposit.gravity_m_s2,
        skin,
        tangential=tangential,
        rolling=False,
    )
    sys_.set_threads(max(0, int(threads)), chunks=FORCE_CHUNKS if radius.size >= CHUNKED_MIN_GRAINS else 1)
    dt = SETTLE_NUMERICS.dt_fraction * contact_period(mass, tables[0])
    sys_.compute_forces(dt)
    scale = float(np.sum(mass * max(deposit.gravity_m_s2, 1e-3) * radius))
    # 0.01 s of settling per kernel call, fewer steps for very large deposits: progress and
    # Ctrl-C are seen between calls. (The chunk sets where the kinetic energy is sampled and
    # where the kernel's half kicks fall, so it changes the settled deposit: keep it unless
    # PACKING_VERSION changes.)
    chunk = max(1, int(0.01 / dt))
    if chunk * radius.size > KERNEL_CALL_GRAIN_STEPS:
        chunk = max(1, int(KERNEL_CALL_GRAIN_STEPS / radius.size))
    t = 0.0
    held = sys_.new_state()
    releases = 0  # release checks the packing failed (it moved on)
    fire = None  # the FIRE relaxation's state, once a frictionless packing has collapsed
    fire_dt_max = dt
    gravity = max(deposit.gravity_m_s2, 1e-3)
    while True:
        if fire is None:
            sys_.run(chunk, t, dt, K.MOTION_CONSTANT_ACCELERATION, local_damping=SETTLE_LOCAL_DAMPING)
            t += chunk * dt
        else:
            t0_fire = fire[K.FIRE_TIME]
            sys_.relax(chunk, fire, dt_max=fire_dt_max, dt_min=FIRE_DT_MIN * dt)
            t += fire[K.FIRE_TIME] - t0_fire
        ke = sys_.kinetic_energy()
        if progress is not None:
            progress(t, ke / scale)
        if fire is None and not tangential and t >= 0.2 and ke < FIRE_FROM_KE * scale:
            # Collapsed: what is left is the frictionless packing's slow creep to rest (85 % of
            # the time on the paper's deposit). FIRE relaxes it, the path does not matter.
            fire = sys_.new_fire_state(dt)
            fire_dt_max = FIRE_DT_MAX * dt
        settled = ke < deposit.settle_ke_ratio * scale
        if fire is not None:  # FIRE zeroes velocities at every reset: the forces must be in balance too
            settled = settled and residual_force(sys_, gravity) < FIRE_RESIDUAL
        if t >= 0.2 and settled and len(sys_.contact_pairs()[0]) > 0:
            at_rest, _ = release_check(sys_, t, dt, held)
            if at_rest:
                break  # at rest: the state as it settled, not as it was released
            # A pause between two avalanches (frictional settling is intermittent): released,
            # the packing moved on. Settle on from there.
            t += RELEASE_CHECK_S
            releases += 1
        if t > SETTLE_MAX_TIME_S:
            raise SimulationError(
                f"deposit did not settle within {SETTLE_MAX_TIME_S} s simulated "
                f"(kinetic energy ratio {ke / scale:.3g} > {deposit.settle_ke_ratio})"
            )
    sys_.vel[:] = 0.0
    sys_.omega[:] = 0.0
    sys_.settle_time_s = t
    sys_.settle_releases = releases
    sys_.settle_fire_time_s = 0.0 if fire is None else float(fire[K.FIRE_TIME])  # of t, relaxed by FIRE
    return sys_


def residual_force(sys_: GrainSystem, gravity: float) -> float:
    """The largest net force on a grain over its weight, max |F_i| / (m_i g) [-] (F: the force
    pass's last, gravity included): 0 in equilibrium."""
    return float(np.max(np.hypot(sys_.force[:, 0], sys_.force[:, 1]) / (sys_.mass * gravity)))


def contact_period(mass, kn_table) -> float:
    """Shortest contact period T_c = 2 pi sqrt(m_eff,min / k_n,max) [s] (two lightest grains)."""
    m_eff = 0.5 * float(np.min(mass))
    return 2.0 * math.pi * math.sqrt(m_eff / float(np.max(kn_table)))


_STATE_FIELDS = ("pos", "radius", "mass", "inertia", "mat", "wall_hist")


def cache_path(deposit: Deposit) -> Path:
    """The deposit cache entry of ``deposit``."""
    return cache_dir() / f"deposit-{deposit_key(deposit)}.npz"


def forget_cached(deposit: Deposit, why: str) -> None:
    """Remove ``deposit``'s cache entry, with a warning naming it and ``why``: the next
    :func:`load_or_settle` settles it again."""
    path = cache_path(deposit)
    warn(f"deposit cache entry {path} cannot be used ({why}); it is removed and the deposit settled again")
    try:
        path.unlink()
    except OSError:
        pass


def load_or_settle(deposit: Deposit, use_cache: bool = True, progress=None, threads: int = 0):
    """Settled (pos, radius, mass, inertia, mat, wall_hist, nb_start, nb_j, nb_hist) and
    whether it came from the cache; ``threads`` settles (see :func:`settle`)."""
    path = cache_path(deposit)
    if use_cache and path.exists():
        state = _read_cached(path, deposit)
        if state is not None:
            return state, True
    sys_ = settle(deposit, progress, threads)
    start, nbj, hist = sys_.live()
    state = {k: getattr(sys_, k) for k in _STATE_FIELDS}
    state.update(
        nb_start=start,
        nb_j=nbj[: start[-1]],
        nb_hist=hist[: start[-1]],
        settle_time_s=np.array(sys_.settle_time_s),
        settle_releases=np.array(sys_.settle_releases),
    )
    if use_cache:
        _write_cached(path, state)
    return state, False


_NEEDED = (*_STATE_FIELDS, "nb_start", "nb_j", "nb_hist")


def check_settled_state(state: dict, deposit: Deposit) -> None:
    """Refuse a settled state that is not a physical settling of ``deposit`` (raises
    ValueError naming the first problem): the arrays and grain count of its key, finite values,
    radii inside the layers' ranges, masses and inertias of the deposit's mass model, grains
    inside the periodic column and above the base within a settled column's height, and
    contact overlaps inside the DEM's instability guard (half a radius)."""
    missing = [k for k in _NEEDED if k not in state]
    if missing:
        raise ValueError(f"it lacks {missing[0]!r}")
    n = deposit.n_grains
    pos, radius, mass, inertia, mat = (
        np.asarray(state[k]) for k in ("pos", "radius", "mass", "inertia", "mat")
    )
    if pos.shape != (n, 2) or radius.shape != (n,) or state["nb_start"].shape != (n + 1,):
        raise ValueError(f"it holds {pos.shape[0] if pos.ndim else 0} grains, not {n}")
    if not all(np.isfinite(state[k]).all() for k in ("pos", "radius", "mass", "inertia", "nb_hist")):
        raise ValueError("it holds non-finite values")
    layers = deposit.layers
    if mat.min() < 0 or mat.max() >= len(layers):
        raise ValueError(f"its material indices lie outside the deposit's {len(layers)} layers")
    r_lo = np.array([L.radius_min_m for L in layers])[mat]
    r_hi = np.array([L.radius_max_m for L in layers])[mat]
    if not ((radius >= r_lo * (1 - 1e-9)) & (radius <= r_hi * (1 + 1e-9))).all():
        raise ValueError("its radii lie outside the layers' [radius_min_m, radius_max_m]")
    m_ref, i_ref = grain_mass(deposit, radius, np.array([L.density_kg_m3 for L in layers])[mat])
    if not (np.allclose(mass, m_ref, rtol=1e-9, atol=0) and np.allclose(inertia, i_ref, rtol=1e-9, atol=0)):
        raise ValueError(f"its masses are not those of the {deposit.mass_model} mass model of its radii")
    width, r_max = deposit.width_m, float(radius.max())
    top = 2.0 * float(np.sum((2.0 * radius) ** 2)) / width + 2.0 * r_max  # twice a column of boxes
    # x is not wrapped into the cell (the contact law uses the minimum image), but settling
    # moves no grain by a whole column width
    if not ((pos[:, 0] >= -width) & (pos[:, 0] <= 2.0 * width)).all():
        raise ValueError(f"grains lie outside the periodic column (-{width:g} <= x <= {2 * width:g} m)")
    if not ((pos[:, 1] >= -r_max) & (pos[:, 1] <= top)).all():
        raise ValueError(
            f"grains lie outside 0 <= y <= {top:.3g} m (below the base or above any settled column)"
        )
    lift = float(np.min(pos[:, 1] - radius))
    if lift > 0.01 * r_max:  # a settled column rests on its base, its lowest grains pressed on it
        raise ValueError(f"no grain rests on the base (the lowest is {lift:.3g} m above it): not settled")
    start, nbj = np.asarray(state["nb_start"]), np.asarray(state["nb_j"])
    if (
        start[0] != 0
        or (np.diff(start) < 0).any()
        or start[-1] != nbj.size
        or (nbj.size and (nbj.min() < 0 or nbj.max() >= n))
    ):
        raise ValueError("its neighbour list does not index its grains")
    i = np.repeat(np.arange(n), np.diff(start))
    dx = pos[nbj, 0] - pos[i, 0]
    dx -= width * np.floor(dx / width + 0.5)
    gap = np.hypot(dx, pos[nbj, 1] - pos[i, 1]) - radius[i] - radius[nbj]
    worst = float(np.max(-gap / np.minimum(radius[i], radius[nbj]), initial=0.0))
    if worst > 0.5:
        raise ValueError(f"two grains overlap by {worst:.3g} x the smaller radius (a settled deposit: < 0.5)")


def _read_cached(path: Path, deposit: Deposit):
    """The cached state, or None (and the file removed, with a warning naming it) if it cannot
    be read or is not a physical settling of this deposit (:func:`check_settled_state`): a
    truncated, emptied, foreign or altered file is settled anew."""
    try:
        with np.load(path) as data:
            state = {k: data[k] for k in data.files}
        check_settled_state(state, deposit)
        return state
    except Exception as err:  # noqa: BLE001 - zip, pickle, EOF, shape: any unusable entry is rebuilt
        why = str(err)
        if "pickle" in why.lower():  # numpy's advice to unpickle a file we did not write: not ours to give
            why = "it holds data that is not a settled deposit of this project"
        forget_cached(deposit, f"{type(err).__name__}: {why}")
        return None


def _write_cached(path: Path, state: dict) -> None:
    """Atomic (sandframe_common.atomic): two runs at once, a killed run or a full disk never
    leave a half-written entry under the real name; a failure is a warning, the run goes on."""
    try:
        atomic_write(path, lambda tmp: np.savez(tmp, **state), make_parents=True)
    except OSError as err:
        warn(f"deposit cache entry {path} not written ({err}); the run goes on")
