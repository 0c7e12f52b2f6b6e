"""Small grain systems built directly (no settling) for the DEM tests."""

import numpy as np

from soil_fmu.config import Layer
from soil_fmu.system import GrainSystem, pair_tables


def layer(**kw):
    base = dict(
        n_grains=1, radius_min_m=0.01, radius_max_m=0.01, k_n=1.2e6, k_s=9.6e5, restitution=0.5, friction=0.0
    )
    base.update(kw)
    return Layer(**base)


def system(
    pos,
    radius,
    *,
    lay=None,
    width=1.0,
    gravity=0.0,
    density=2600.0,
    skin=None,
    tangential=None,
    rolling=False,
):
    lay = lay or layer()
    radius = np.asarray(radius, dtype=float)
    mass = 4.0 / 3.0 * np.pi * radius**3 * density
    inertia = 0.4 * mass * radius**2
    mat = np.zeros(radius.size, np.int64)
    tables = pair_tables([lay])
    if tangential is None:
        tangential = lay.friction > 0.0
    skin = 0.3 * float(np.mean(radius)) if skin is None else skin
    return GrainSystem(
        np.asarray(pos, dtype=float),
        radius,
        mass,
        inertia,
        mat,
        tables,
        width,
        gravity,
        skin,
        tangential=tangential,
        rolling=rolling,
    )
