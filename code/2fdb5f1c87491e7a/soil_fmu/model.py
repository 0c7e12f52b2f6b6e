"""SoilModel: the shaken deposit behind one call, advance(t, h, bedrock_acceleration).

The surface signal is the mean over the surface band (grains whose top lies within
``surface_band_diameters`` mean diameters of the free surface after settling). The
reported acceleration is the change of the band's mean vertical velocity over the
communication step divided by h: the mean acceleration over the step, so a structure
driven by it (held over the step) gets the right base velocity at every step end,
even when surface grains fly and land within the step.
"""

import math
from dataclasses import replace

import numpy as np

from sandframe_common.errors import ConfigError, require_positive
from sandframe_common.motion import check_input_acceleration
from sandframe_common.records import check_coverage, record_mean_acceleration

from . import kernels as K
from .config import HORIZONTAL_OUTPUTS, MAX_DEM_STEPS_PER_STEP, OUTPUTS, RECORD_KINDS, SoilConfig
from .density import with_density
from .measure import measure_deposit, surface_band
from .packing import contact_period, deposit_key, forget_cached, load_or_settle
from .system import GrainSystem, SoilInstabilityError, pair_tables

_MOTION = {
    "displacement": K.MOTION_HARMONIC_DISPLACEMENT,
    "velocity": K.MOTION_HARMONIC_VELOCITY,
    "acceleration": K.MOTION_HARMONIC_ACCELERATION,
    "record": K.MOTION_CONSTANT_ACCELERATION,
    "white_noise": K.MOTION_CONSTANT_ACCELERATION,
    "sweep": K.MOTION_CONSTANT_ACCELERATION,
    "input": K.MOTION_CONSTANT_ACCELERATION,
    "none": K.MOTION_CONSTANT_ACCELERATION,
}


def pack_json(text: str) -> str:
    """JSON text as base64 of its zlib compression (no commas, no quotes: CSV-safe)."""
    import base64
    import zlib

    return base64.b64encode(zlib.compress(text.encode(), 9)).decode("ascii")


def _finite(x):
    """``x`` with every non-finite float as None (JSON has no NaN)."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _axis_motion(exc) -> tuple:
    """((kind, amp, omega_f, t_ramp) for the kernel, excitation kind, record time, record
    acceleration, record_pad) of one axis's Excitation."""
    harmonic = exc.kind in ("displacement", "velocity", "acceleration")
    motion = (
        _MOTION[exc.kind],
        exc.amplitude if harmonic else 0.0,
        2.0 * math.pi * exc.frequency_hz,
        exc.ramp_s,
    )
    rec_t = np.asarray(exc.record_time_s, dtype=float)
    rec_a = np.asarray(exc.record_acceleration_m_s2, dtype=float)
    return motion, exc.kind, rec_t, rec_a, exc.record_pad


def base_grains(system) -> np.ndarray:
    """The grains a rough base fixes: those resting on the plane (in contact with it), sorted."""
    return np.flatnonzero(system.pos[:, 1] - system.radius < system.base[0]).astype(np.int64)


def lowest_free_grains(system, fixed) -> np.ndarray:
    """The free grains against the base: on the plane, or (a rough base) touching a fixed grain."""
    s = system
    on_plane = s.pos[:, 1] - s.radius < s.base[0]
    if fixed.size == 0:
        return np.flatnonzero(on_plane)
    is_fixed = np.zeros(s.n, bool)
    is_fixed[fixed] = True
    i, j, _, _ = s.contact_pairs()
    touch = np.zeros(s.n, bool)
    touch[j[is_fixed[i] & ~is_fixed[j]]] = True
    touch[i[is_fixed[j] & ~is_fixed[i]]] = True
    return np.flatnonzero(touch | (on_plane & ~is_fixed))


class SoilModel:
    """The deposit, settled (or loaded from the cache), ready to be shaken.

    After each :meth:`advance` the attributes below hold the step's outputs:
    ``surface_acceleration`` (mean over the step) [m/s2], ``surface_velocity`` [m/s],
    ``surface_displacement`` [m] (band mean, from its settled position),
    ``bedrock_acceleration`` (mean over the step), ``bedrock_velocity``,
    ``bedrock_displacement``, ``base_force`` (mean normal force of the grains on the base
    over the step) [N], ``max_overlap_ratio`` [-], ``kinetic_energy`` [J] (if asked for).

    Probes (``config.outputs.probes``): a band one mean diameter thick at each layer
    interface, its grains fixed at settling (they move with the soil). After each step
    ``probe_acceleration`` (mean over the step) [m/s2] and ``probe_displacement`` (band mean
    from its settled height) [m], one per interface, bottom first; ``probe_height_m`` is
    each band's settled mean height above the base [m], ``surface_band_height_m`` the
    surface band's. With the bedrock (height 0) and the surface band they make the depth
    profile of a run (master.analysis.site.depth_profile).
    """

    def __init__(self, config: SoilConfig, use_cache: bool = True, progress=None):
        # Density as input: the settling friction that gives it, found over cached settlings.
        self.density_search = None
        if config.density_target is not None:
            target = config.density_target
            dep, self.density_search = with_density(
                config.deposit,
                packing_fraction_target=target.get("packing_fraction_target"),
                relative_density=target.get("relative_density"),
                progress=progress,
            )
            config = replace(config, deposit=dep)
        self.config = config
        dep = config.deposit
        state, self.from_cache = load_or_settle(
            dep, use_cache=use_cache, progress=progress, threads=config.numerics.threads
        )
        try:
            self._start(config, state)
        except ConfigError:
            raise  # the scene's own problem (a probe band with no grain): not the cache's
        except Exception as err:  # noqa: BLE001 - a cached entry this model cannot start from
            if not self.from_cache:
                raise
            forget_cached(dep, f"the model cannot start from it ({type(err).__name__}: {err})")
            state, self.from_cache = load_or_settle(
                dep, use_cache=use_cache, progress=progress, threads=config.numerics.threads
            )
            self._start(config, state)

    def _start(self, config: SoilConfig, state: dict) -> None:
        """The grain system, step, base motion and measurement groups from a settled ``state``."""
        dep = config.deposit
        self.settle_time_s = float(state.get("settle_time_s", np.nan))
        self.settle_releases = int(state.get("settle_releases", 0))
        tables = pair_tables(dep.layers)
        skin = config.numerics.skin_ratio * dep.mean_radius_m
        self.system = GrainSystem(
            state["pos"],
            state["radius"],
            state["mass"],
            state["inertia"],
            state["mat"],
            tables,
            dep.width_m,
            dep.gravity_m_s2,
            skin,
            tangential=config.tangential,
            rolling=config.rolling,
        )
        s = self.system
        K.transfer_history(s.n, state["nb_start"], state["nb_j"], state["nb_hist"], *s.live())
        s.wall_hist[:] = state["wall_hist"]
        s.set_threads(config.numerics.threads)
        self.contact_period_s = contact_period(s.mass, s.kn)
        self.stability_limit_s = s.stability_limit()
        num = config.numerics
        if num.dt_s > 0.0:
            if num.dt_s > self.stability_limit_s and not num.allow_unstable:
                raise ConfigError(
                    f"numerics.dt_s = {num.dt_s:.6g} s is not allowed: expected <= the stability limit "
                    f"{self.stability_limit_s:.6g} s of this deposit (set numerics.allow_unstable to "
                    "try anyway; instability is then detected and stopped)"
                )
            self.dt_s = num.dt_s
        else:
            self.dt_s = min(num.dt_fraction * self.contact_period_s, 0.5 * self.stability_limit_s)
        # Each axis's base motion: (kind, amp, omega_f, t_ramp) for the kernel, and its record.
        self._axis = {"y": _axis_motion(config.excitation), "x": _axis_motion(config.excitation_x)}
        self.rough = config.rough_base
        self.horizontal = config.horizontal
        # The plane carries the vertical motion, as in the paper, unless the base is rough: then
        # the base (the plane and the grains fixed to it) moves in its own frame along both axes.
        rest = (K.MOTION_CONSTANT_ACCELERATION, 0.0, 0.0, 0.0)
        self._plane = rest if self.rough else self._axis["y"][0]
        self._motion, self._amp, self._omega_f, self._t_ramp = self._plane
        self.fixed_grains = base_grains(s) if self.rough else np.zeros(0, np.int64)
        s.set_frame(
            motion_x=self._axis["x"][0] if self.horizontal else None,
            motion_y=self._axis["y"][0] if self.rough else None,
            fixed=self.fixed_grains if self.rough else None,
        )
        # Measurement groups: 0 = surface band, 1.. = layer-interface probes.
        d_mean = 2.0 * dep.mean_radius_m
        band, self.surface_height_m = surface_band(
            s.pos, s.radius, dep.width_m, config.outputs.surface_band_diameters * d_mean
        )
        self.group = np.where(band, 0, -1).astype(np.int64)
        self.interface_height_m = np.zeros(0)
        if config.outputs.probes:
            heights = []
            for k in range(len(dep.layers) - 1):
                below, above = s.pos[s.mat == k, 1], s.pos[s.mat == k + 1, 1]
                h_int = 0.5 * (below.max() + above.min())
                heights.append(h_int)
                sel = (np.abs(s.pos[:, 1] - h_int) < 0.5 * d_mean) & (self.group < 0)
                self.group[sel] = k + 1
            self.interface_height_m = np.array(heights)
        # The lowest free grains (on the plane, or on the fixed grains): the base slip's group.
        self._slip_group = 1 + self.interface_height_m.size
        lowest = lowest_free_grains(s, self.fixed_grains)
        self.group[lowest[self.group[lowest] < 0]] = self._slip_group
        self.n_groups = self._slip_group + 1
        counts = np.bincount(self.group[self.group >= 0], minlength=self.n_groups).astype(float)
        if not (counts[:-1] > 0).all():  # a layer interface with no grain centre within half a diameter
            raise ConfigError(
                f"record_probes: the probe band at layer interface {int(np.argmin(counts))} holds no grain; "
                "expected layers thick enough to hold a band one mean diameter thick"
            )
        self._inv_count = 1.0 / np.maximum(counts, 1.0)
        self._gv, self._gv0 = np.zeros(self.n_groups), np.zeros(self.n_groups)
        self._gy, self._gy0 = np.zeros(self.n_groups), np.zeros(self.n_groups)
        K.group_means(s.vel, s.pos, self.group, self._inv_count, self._gv, self._gy0)
        self._gvx, self._gvx0 = np.zeros(self.n_groups), np.zeros(self.n_groups)
        self._gx, self._gx0 = np.zeros(self.n_groups), np.zeros(self.n_groups)
        K.group_means_x(s.vel, s.pos, self.group, self._inv_count, self._gvx, self._gx0)
        self.n_surface_grains = int(counts[0])
        # The settled state as a geotechnical engineer describes it (soil_fmu.measure; ms).
        thickness = dep.disk_thickness_m if dep.mass_model == "disk" else d_mean
        self.deposit_state = measure_deposit(s, len(dep.layers), self.surface_height_m, thickness)
        self.deposit_state["settle_friction"] = dep.settle_friction
        # how often settling was released and moved on (soil_fmu.packing.release_check)
        self.deposit_state["settle_releases"] = int(self.settle_releases)
        if self.density_search is not None:
            self.deposit_state["density_target"] = self.density_search
        self._band_y0 = float(self._gy0[0])
        self.surface_band_height_m = self._band_y0
        self.probe_height_m = self._gy0[1 : self._slip_group].copy()
        n_probes = self._slip_group - 1
        self.probe_acceleration, self.probe_displacement = np.zeros(n_probes), np.zeros(n_probes)
        self.probe_acceleration_x, self.probe_displacement_x = np.zeros(n_probes), np.zeros(n_probes)
        self._probes_before = np.zeros((4, n_probes))
        self._snapshot = s.new_state()
        self._initial = (
            s.pos.copy(),
            s.vel.copy(),
            s.omega.copy(),
            s.wall_hist.copy(),
            tuple(a.copy() for a in s.live()),
        )
        self.reset()

    # -- properties users need to see -------------------------------------------------------------
    @property
    def n_grains(self) -> int:
        """Grains in the deposit."""
        return self.system.n

    @property
    def n_probes(self) -> int:
        """Layer-interface probes measured (0 unless record_probes)."""
        return self._slip_group - 1

    @property
    def n_fixed(self) -> int:
        """Grains fixed to a rough base (0 on the plane)."""
        return int(self.fixed_grains.size)

    @property
    def base_contact(self) -> str:
        """The base in use: 'rough' (grains fixed to it) or 'plane'."""
        return "rough" if self.rough else "plane"

    @property
    def mass_model(self) -> str:
        """'sphere' or 'disk': how grain masses were computed."""
        return self.config.deposit.mass_model

    @property
    def deposit_state_json(self) -> str:
        """:attr:`deposit_state` as JSON (NaN as null)."""
        import json

        return json.dumps(_finite(self.deposit_state))

    @property
    def deposit_state_packed(self) -> str:
        """The FMU's ``deposit_state`` variable: the JSON, zlib-compressed, in base64. Packed
        because hosts write String variables into CSV unquoted (ecos does), and a JSON's commas
        would shift every later column; the scalars are Real variables of their own."""
        return pack_json(self.deposit_state_json)

    @property
    def deposit_height_m(self) -> float:
        """Settled free-surface height above the base [m]."""
        return self.surface_height_m

    def reset(self) -> None:
        """Back to the settled deposit at rest, t = 0 (fmi2Reset)."""
        s = self.system
        pos, vel, omega, wall, (start, nbj, hist) = self._initial
        s.pos[:] = pos
        s.vel[:] = vel
        s.omega[:] = omega
        s.wall_hist[:] = wall
        s.current[0] = 0
        s.nb_start[0][:] = start
        s.nb_j[0][: nbj.size] = nbj
        s.nb_hist[0][: hist.shape[0]] = hist
        s.ref_pos[:] = s.pos
        s.refresh_coefficients()
        for state, motion in (
            (s.base, self._plane),
            (s.base_x, s.frame_motion[0]),
            (s.base_fy, s.frame_motion[1]),
        ):
            state[:] = 0.0
            if motion[0] != K.MOTION_CONSTANT_ACCELERATION:
                state[:] = K.base_motion(*motion, 0.0, state)
        s.frame_applied[:] = 0.0  # compute_forces makes them without the frame's acceleration
        if s.frame_active:  # at rest in the ground's frame: moving against the base's (an impulsive start)
            free = np.ones(s.n, bool)
            free[self.fixed_grains] = False
            s.vel[free, 0] -= s.base_x[1]
            s.vel[free, 1] -= s.base_fy[1]
        s.compute_forces(self.dt_s)
        self.time_s = 0.0
        self.grain_steps = 0
        self.surface_acceleration = 0.0
        self.surface_velocity = 0.0
        self.surface_displacement = 0.0
        vertical = s.base_fy if self.rough else s.base
        self.bedrock_acceleration = float(vertical[2])
        self.bedrock_velocity = float(vertical[1])
        self.bedrock_displacement = float(vertical[0])
        for name in HORIZONTAL_OUTPUTS:
            setattr(self, name, 0.0)
        self.base_acceleration_x = float(s.base_x[2])
        self.base_velocity_x = float(s.base_x[1])
        self.base_displacement_x = float(s.base_x[0])
        self.base_force = float(np.sum(s.mass) * self.config.deposit.gravity_m_s2)
        self.max_overlap_ratio = 0.0
        self.kinetic_energy = s.kinetic_energy() if self.config.outputs.energy else 0.0
        self.probe_acceleration[:] = 0.0
        self.probe_displacement[:] = 0.0
        self.probe_acceleration_x[:] = 0.0
        self.probe_displacement_x[:] = 0.0

    def substeps(self, h: float) -> int:
        """DEM steps for a communication step ``h`` [s] (``h`` / dt, at least 1); a step that
        asks for more than MAX_DEM_STEPS_PER_STEP is refused before any work, naming the count."""
        n = max(1, math.ceil(h / self.dt_s - 1e-9))
        if n > MAX_DEM_STEPS_PER_STEP:
            raise ConfigError(
                f"communication step h = {h:g} s is not allowed: with the DEM step {self.dt_s:.3g} s it "
                f"asks for {n:.3g} DEM steps ({n * self.n_grains:.3g} grain-steps, about "
                f"{n * self.n_grains * 4e-8:.3g} s of work); expected at most {MAX_DEM_STEPS_PER_STEP:.0e} "
                "per step: a shorter h"
            )
        return n

    # -- the whole state (FMU get/set/serialize state, checkpoints) --------------------------------
    def get_state(self) -> dict:
        """A copy of everything the next step depends on: grains, the live neighbour list with
        its contact history, the base's state, clock, accumulators and outputs. Restoring it
        with :meth:`set_state` continues bit-identically."""
        state = self.system.new_state()
        self.system.save_state(state)
        state.update({k: getattr(self, k) for k in self._OUTPUT_NAMES})
        state.update(
            deposit_key=deposit_key(self.config.deposit),  # set_state refuses another deposit's
            time_s=self.time_s,
            grain_steps=self.grain_steps,
            probe_acceleration=self.probe_acceleration.copy(),
            probe_displacement=self.probe_displacement.copy(),
            probe_acceleration_x=self.probe_acceleration_x.copy(),
            probe_displacement_x=self.probe_displacement_x.copy(),
        )
        return state

    def set_state(self, state: dict) -> None:
        """Back to a state from :meth:`get_state` (of a model of the same deposit)."""
        if state["pos"].shape != self.system.pos.shape:
            raise ConfigError(
                f"state of {state['pos'].shape[0]} grains is not allowed: this deposit has {self.n_grains}"
            )
        key = deposit_key(self.config.deposit)
        if str(state.get("deposit_key", "")) != key:
            raise ConfigError(
                f"state of deposit {state.get('deposit_key', '(none named)')} is not allowed: this is "
                f"deposit {key} (same grain count, other soil parameters or seed)"
            )
        self.system.restore_state(state)
        for k in self._OUTPUT_NAMES:
            setattr(self, k, float(state.get(k, 0.0)))  # the horizontal ones: 0 in an older state
        self.time_s = float(state["time_s"])
        self.grain_steps = int(state["grain_steps"])
        self.probe_acceleration[:] = state["probe_acceleration"]
        self.probe_displacement[:] = state.get("probe_displacement", 0.0)
        self.probe_acceleration_x[:] = state.get("probe_acceleration_x", 0.0)
        self.probe_displacement_x[:] = state.get("probe_displacement_x", 0.0)

    _OUTPUT_NAMES = tuple(name for name, _ in OUTPUTS)

    def advance(
        self,
        t: float,
        h: float,
        bedrock_acceleration: float | None = None,
        bedrock_acceleration_x: float | None = None,
    ) -> None:
        """Advance from ``t`` to ``t + h`` [s]. ``bedrock_acceleration`` (vertical) and
        ``bedrock_acceleration_x`` (horizontal) [m/s2] are used (held over the step) where that
        axis's excitation kind is 'input'.

        Transactional: if the step fails (a refused input, an instability, a non-finite
        output, Ctrl-C inside it) the deposit and the outputs are back at ``t`` and the
        error is raised; the same step may then be retried or the run ended."""
        require_positive("step size h", h)
        held = {"y": bedrock_acceleration, "x": bedrock_acceleration_x}
        for axis, name in (("y", "bedrock_acceleration_input"), ("x", "bedrock_acceleration_x")):
            if self._axis[axis][1] == "input":
                held[axis] = 0.0 if held[axis] is None else float(held[axis])
                check_input_acceleration(name, held[axis], t)
        self.system.save_state(self._snapshot)
        before = tuple(getattr(self, k) for k in self._OUTPUT_NAMES)
        clock = self.time_s, self.grain_steps
        probes = (self.probe_acceleration, self.probe_displacement, self.probe_acceleration_x,
                  self.probe_displacement_x)  # fmt: skip
        for row, values in zip(self._probes_before, probes, strict=True):
            row[:] = values
        try:
            self._advance(t, h, held)
            bad = [k for k in self._OUTPUT_NAMES if not math.isfinite(getattr(self, k))]
            if self.n_probes and not all(
                np.isfinite(p).all()
                for p in (self.probe_acceleration, self.probe_displacement, self.probe_acceleration_x,
                          self.probe_displacement_x)
            ):  # fmt: skip
                bad.append("probe_acceleration")
            if bad:
                raise SoilInstabilityError(
                    f"non-finite output {bad[0]} = {getattr(self, bad[0])!r} at t = {t + h:.6g} s "
                    "(the step is undone)"
                )
        except BaseException:
            self.system.restore_state(self._snapshot)
            for k, v in zip(self._OUTPUT_NAMES, before, strict=True):
                setattr(self, k, v)
            self.time_s, self.grain_steps = clock
            for row, values in zip(self._probes_before, probes, strict=True):
                values[:] = row
            raise

    def _held_acceleration(self, axis: str, t: float, h: float, given: float | None) -> float | None:
        """The acceleration an axis holds over [t, t + h] (input, record kinds, none), or None
        where its motion is a closed form the kernel evaluates."""
        _, kind, rec_t, rec_a, pad = self._axis[axis]
        if kind == "input":
            return given
        if kind in RECORD_KINDS:
            name = "record_file" if axis == "y" else "x_record_file"
            check_coverage(rec_t, t + h, name, pad, start_s=t)
            return record_mean_acceleration(rec_t, rec_a, t, t + h)
        if kind == "none":
            return 0.0
        return None

    def _advance(self, t: float, h: float, held: dict) -> None:
        s = self.system
        vertical = s.base_fy if self.rough else s.base
        a = self._held_acceleration("y", t, h, held["y"])
        if a is not None:
            vertical[2] = a
        if self.horizontal:
            a = self._held_acceleration("x", t, h, held["x"])
            if a is not None:
                s.base_x[2] = a
        n_sub = self.substeps(h)
        dt = h / n_sub
        K.group_means(s.vel, s.pos, self.group, self._inv_count, self._gv0, self._gy)
        if self.horizontal:
            K.group_means_x(s.vel, s.pos, self.group, self._inv_count, self._gvx0, self._gx)
        vb0, vbx0 = float(vertical[1]), float(s.base_x[1])
        stats = s.run(
            n_sub,
            t,
            dt,
            self._motion,
            self._amp,
            self._omega_f,
            max_overlap_ratio=self.config.numerics.max_overlap_ratio,
            t_ramp=self._t_ramp,
        )
        K.group_means(s.vel, s.pos, self.group, self._inv_count, self._gv, self._gy)
        self.surface_acceleration = (self._gv[0] - self._gv0[0]) / h
        self.surface_velocity = float(self._gv[0])
        self.surface_displacement = float(self._gy[0]) - self._band_y0
        probes = slice(1, self._slip_group)
        if self.n_probes:
            np.subtract(self._gv[probes], self._gv0[probes], out=self.probe_acceleration)
            self.probe_acceleration /= h
            np.subtract(self._gy[probes], self._gy0[probes], out=self.probe_displacement)
        self.bedrock_acceleration = (float(vertical[1]) - vb0) / h
        self.bedrock_velocity = float(vertical[1])
        self.bedrock_displacement = float(vertical[0])
        if self.rough:  # the grains' motion is the base's frame's: add the frame's own
            self.surface_acceleration += self.bedrock_acceleration
            self.surface_velocity += self.bedrock_velocity
            self.surface_displacement += self.bedrock_displacement
            self.probe_acceleration += self.bedrock_acceleration
            self.probe_displacement += self.bedrock_displacement
        if self.horizontal:
            self._horizontal_outputs(h, vbx0, probes)
        self.base_force = float(stats[K.STAT_BASE_FORCE])
        self.max_overlap_ratio = float(stats[K.STAT_MAX_OVERLAP])
        if self.config.outputs.energy:
            self.kinetic_energy = s.kinetic_energy()
        self.time_s = t + h
        self.grain_steps += n_sub * s.n

    def _horizontal_outputs(self, h: float, vbx0: float, probes: slice) -> None:
        """The x outputs after a step: the grains' motion in the base's frame plus the base's."""
        s = self.system
        K.group_means_x(s.vel, s.pos, self.group, self._inv_count, self._gvx, self._gx)
        self.base_acceleration_x = (float(s.base_x[1]) - vbx0) / h
        self.base_velocity_x = float(s.base_x[1])
        self.base_displacement_x = float(s.base_x[0])
        self.surface_acceleration_x = (self._gvx[0] - self._gvx0[0]) / h + self.base_acceleration_x
        self.surface_velocity_x = float(self._gvx[0]) + self.base_velocity_x
        self.surface_displacement_x = float(self._gx[0] - self._gx0[0]) + self.base_displacement_x
        self.base_slip_x = float(self._gx[self._slip_group] - self._gx0[self._slip_group])
        if self.n_probes:
            np.subtract(self._gvx[probes], self._gvx0[probes], out=self.probe_acceleration_x)
            self.probe_acceleration_x /= h
            self.probe_acceleration_x += self.base_acceleration_x
            np.subtract(self._gx[probes], self._gx0[probes], out=self.probe_displacement_x)
            self.probe_displacement_x += self.base_displacement_x
