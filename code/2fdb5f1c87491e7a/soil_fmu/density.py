"""A deposit of the density the user asks for: packing fraction or relative density as input.

A user specifies sand by its density, not by the friction it was poured with. The density of
a settled granular column is set by how it was prepared - here the friction during settling
(frictionless settling packs densest; the more friction, the looser) - so a target density is
reached by finding that settling friction:

- the **range** these grains can reach: the frictionless preparation gives the densest bulk
  packing phi_max (e_min), one with settling friction ``MU_LOOSEST`` the loosest phi_min
  (e_max); both are ordinary cached settlings;
- ``packing_fraction`` (bulk, as soil_fmu.measure defines it) within [phi_min, phi_max] ->
  bisection on the settling friction over cached settlings until the bulk packing fraction is
  within ``tolerance`` (default +-0.005) of the target; ``relative_density`` D_r in [0, 1] ->
  the target e = e_max - D_r (e_max - e_min), phi = 1 / (1 + e);
- a target outside the range, or one the bisection does not reach within ``MAX_SETTLINGS``
  settlings (the packing fraction of one packing sample is not exactly monotonic in the
  friction), is refused, naming the range and the closest it reached.

Every settling is the deposit cache's (soil_fmu.packing), so a second run with the same target
settles nothing. The contact stiffness, the shaking friction and everything else stay as the
deposit (and its preset) say; only the settling friction is chosen.
"""

from dataclasses import replace

import numpy as np

from sandframe_common.errors import ConfigError

from .measure import packing_fraction, surface_band
from .packing import load_or_settle

MU_LOOSEST = 1.0  # settling friction of the loosest preparation (e_max)
TOLERANCE = 0.005  # on the bulk packing fraction
MAX_SETTLINGS = 12
MARGIN_DIAMETERS = 3.0  # as soil_fmu.measure's bulk window


def bulk_packing_fraction(deposit, progress=None) -> float:
    """Bulk packing fraction of ``deposit`` settled (from the cache, or settled now)."""
    state, _ = load_or_settle(deposit, progress=progress)
    pos, r = state["pos"], state["radius"]
    _, surface = surface_band(pos, r, deposit.width_m, 0.0)
    diameter = 2.0 * float(np.mean(r))
    margin = MARGIN_DIAMETERS * diameter
    phi = packing_fraction(pos[:, 1], r, deposit.width_m, margin, surface - margin)
    if surface - 2.0 * margin < diameter or not np.isfinite(phi):  # no bulk to measure ("nan to nan")
        raise ConfigError(
            f"a density target needs a bulk to measure: this deposit settles {surface / diameter:.3g} mean "
            f"diameters high, and the bulk window lies {MARGIN_DIAMETERS:g} diameters inside the base and "
            f"the surface; expected a deposit at least {2 * MARGIN_DIAMETERS + 1:g} diameters high (more "
            "grains, or a narrower width_m)"
        )
    return phi


def density_range(deposit, progress=None) -> dict:
    """The loosest and densest bulk packing fraction these grains reach, and e_max, e_min."""
    dense = bulk_packing_fraction(replace(deposit, settle_friction=0.0), progress)
    loose = bulk_packing_fraction(replace(deposit, settle_friction=MU_LOOSEST), progress)
    return {
        "packing_fraction_min": loose,
        "packing_fraction_max": dense,
        "void_ratio_max": (1.0 - loose) / loose,
        "void_ratio_min": (1.0 - dense) / dense,
        "settle_friction_range": [0.0, MU_LOOSEST],
    }


def target_from_relative_density(dr: float, rng: dict) -> float:
    """The bulk packing fraction of relative density ``dr`` (e = e_max - D_r (e_max - e_min))."""
    e = rng["void_ratio_max"] - dr * (rng["void_ratio_max"] - rng["void_ratio_min"])
    return 1.0 / (1.0 + e)


def with_density(deposit, packing_fraction_target: float | None = None, relative_density: float | None = None,
                 tolerance: float = TOLERANCE, progress=None):  # fmt: skip
    """(deposit with the settling friction that gives the target density, the search's record).

    Exactly one of ``packing_fraction_target`` and ``relative_density``. Raises ConfigError
    with the reachable range when the target cannot be made (see the module docstring)."""
    rng = density_range(deposit, progress)
    lo_phi, hi_phi = rng["packing_fraction_min"], rng["packing_fraction_max"]
    if relative_density is not None:
        target = target_from_relative_density(relative_density, rng)
        asked = f"relative_density = {relative_density:g} (packing fraction {target:.4f})"
    else:
        target = float(packing_fraction_target)
        asked = f"packing_fraction = {target:g}"
    span = (
        f"these grains reach bulk packing fractions {lo_phi:.4f} (settling friction {MU_LOOSEST:g}, "
        f"e_max = {rng['void_ratio_max']:.4f}) to {hi_phi:.4f} (frictionless, "
        f"e_min = {rng['void_ratio_min']:.4f})"
    )
    if not lo_phi - tolerance <= target <= hi_phi + tolerance:
        raise ConfigError(f"{asked} is not allowed: {span}")
    tried = [(0.0, hi_phi), (MU_LOOSEST, lo_phi)]
    a, b = 0.0, MU_LOOSEST  # phi(a) >= target >= phi(b) (on average: phi falls with friction)
    best = min(tried, key=lambda p: abs(p[1] - target))
    while abs(best[1] - target) > tolerance and len(tried) < MAX_SETTLINGS:
        mid = 0.5 * (a + b)
        phi = bulk_packing_fraction(replace(deposit, settle_friction=mid), progress)
        tried.append((mid, phi))
        if phi > target:
            a = mid
        else:
            b = mid
        best = min(tried, key=lambda p: abs(p[1] - target))
    if abs(best[1] - target) > tolerance:
        raise ConfigError(
            f"{asked} could not be reached within +-{tolerance:g} in {len(tried)} settlings (closest: "
            f"{best[1]:.4f} at settling friction {best[0]:.4g}); {span}"
        )
    record = {
        "asked": asked,
        "target_packing_fraction": target,
        "tolerance": tolerance,
        "settle_friction": best[0],
        "reached_packing_fraction": best[1],
        "settlings": [{"settle_friction": m, "packing_fraction": p} for m, p in tried],
        **rng,
    }
    if relative_density is not None:
        e = (1.0 - best[1]) / best[1]
        record["relative_density"] = relative_density
        record["reached_relative_density"] = (rng["void_ratio_max"] - e) / (
            rng["void_ratio_max"] - rng["void_ratio_min"]
        )
    return replace(deposit, settle_friction=best[0]), record
