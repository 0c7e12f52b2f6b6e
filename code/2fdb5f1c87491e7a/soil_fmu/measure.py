"""The settled deposit described the way a geotechnical engineer describes sand.

From one settled state (positions, radii, contact network, spring history) this measures:

- **packing fraction** phi (2D area fraction of the disks, each disk's area clipped exactly to
  the window) and **void ratio** e = (1 - phi) / phi, in a bulk window that starts
  ``margin_diameters`` mean diameters above the base and ends as far below the free surface
  (the base orders the grains near it and the surface is loose, so neither is bulk), overall
  and per layer (each layer's own window between its lowest and highest grain centre, less the
  same margin where it meets the base or the surface and one diameter at an interface);
- **coordination number** Z (contacts per grain, grains with centres in the window; a contact
  is a positive overlap, grain-grain or with the base) and the **mechanical** one, Z_m, over
  the grains left when rattlers are removed: a grain with fewer than two contacts carries no
  load in a frictional 2D packing, and removing it can leave a neighbour with fewer than two,
  so the removal repeats until no such grain is left (the usual criterion for frictional disks;
  frictionless ones would need three). The rattler fraction is of the window's grains;
- **stress profile**: the Love-Weber stress sigma_ab = (1 / V) sum_c f_a l_b in horizontal
  slabs, each contact's branch vector l weighted by the part of it inside the slab (so the
  slab value is the mean over the slab of the force per length carried across each horizontal
  line), against the **overburden** (the weight of the grains above each line, averaged over
  the slab the same way). In equilibrium the two are equal: their ratio in the bulk window
  checks the state as well as the method. Stresses are given per unit area of a column
  ``thickness_m`` thick: the disk thickness for ``mass_model = 'disk'``, one mean diameter for
  'sphere' (a monolayer of spheres);
- **K0** = sigma_xx / sigma_yy summed over the bulk window's slabs (the lateral confinement the
  settling left), and the settled height of each layer (its highest grain top above the base);
- the **bulk density** of each window: the grains' mass inside it, each grain in proportion to
  its clipped area, over the window's volume (the column ``thickness_m`` thick).

Forces are the static ones: f_n = k_n overlap (no dashpot: the deposit is at rest) and the
tangential spring k_s s of the stored history, as the contact law has them.
"""

import math

import numpy as np

COORDINATION_MIN = 2  # fewer contacts: a rattler (frictional disks)


def surface_band(pos, radius, width, thickness_m):
    """Mask of grains whose top lies within ``thickness_m`` below the free surface.

    The free surface is the mean, over bins two mean diameters wide, of the highest grain
    top in each bin (robust to a single grain lying high)."""
    top = pos[:, 1] + radius
    bin_w = 4.0 * float(np.mean(radius))
    n_bins = max(1, int(width / bin_w))
    b = np.minimum((np.mod(pos[:, 0], width) / width * n_bins).astype(int), n_bins - 1)
    highest = np.full(n_bins, -np.inf)
    np.maximum.at(highest, b, top)
    surface = float(np.mean(highest[np.isfinite(highest)]))
    return top > surface - thickness_m, surface


def clipped_area(y, r, y0, y1):
    """Area [m2] of each disk (centre height y, radius r) between the lines y0 and y1."""

    def below(h):
        u = np.clip((h - y) / r, -1.0, 1.0)
        return r * r * (np.arcsin(u) + u * np.sqrt(1.0 - u * u) + 0.5 * math.pi)

    return below(y1) - below(y0)


def packing_fraction(y, r, width, y0, y1) -> float:
    """Area fraction of the disks inside the horizontal window [y0, y1] of a periodic column."""
    if y1 <= y0:
        return float("nan")
    return float(np.sum(clipped_area(y, r, y0, y1)) / (width * (y1 - y0)))


def rattlers(n, i, j, wall_contacts) -> np.ndarray:
    """Mask of rattlers: grains left with fewer than COORDINATION_MIN contacts when such grains
    are removed one round after another (their contacts go with them)."""
    keep = np.ones(n, bool)
    i, j = np.asarray(i), np.asarray(j)
    while True:
        live = keep[i] & keep[j]
        z = np.bincount(i[live], minlength=n) + np.bincount(j[live], minlength=n) + wall_contacts * keep
        drop = keep & (z < COORDINATION_MIN)
        if not drop.any():
            return ~keep
        keep &= ~drop


def slab_stress(y0, y1, yi, ly, fx, fy, lx, thickness, width):
    """(sigma_xx, sigma_yy) [Pa] of each slab [y0[k], y1[k]] from contacts whose branch vector
    starts at height yi and has components (lx, ly), carrying force (fx, fy) on its far end."""
    lo, hi = np.minimum(yi, yi + ly), np.maximum(yi, yi + ly)
    span = hi - lo
    sxx, syy = np.zeros(y0.size), np.zeros(y0.size)
    flat = span <= 1e-12 * (np.abs(ly).max() + 1e-30)
    mid = 0.5 * (lo + hi)
    for k in range(y0.size):
        inside = np.clip(np.minimum(hi, y1[k]) - np.maximum(lo, y0[k]), 0.0, None)
        frac = np.where(
            flat, ((mid >= y0[k]) & (mid < y1[k])).astype(float), inside / np.where(flat, 1.0, span)
        )
        volume = width * (y1[k] - y0[k]) * thickness
        sxx[k] = np.sum(fx * lx * frac) / volume
        syy[k] = np.sum(fy * ly * frac) / volume
    return sxx, syy


def measure_deposit(
    system,
    n_layers: int,
    surface_height_m: float,
    thickness_m: float,
    margin_diameters: float = 3.0,
    slab_diameters: float = 2.0,
) -> dict:
    """The settled state of ``system`` (a GrainSystem at rest on its base), as a JSON-ready dict.

    ``surface_height_m``: the free-surface height above the base (SoilModel's). Keys are in
    the module docstring's terms; heights are above the base [m], stresses in kPa."""
    s = system
    base = float(s.base[0])
    pos, r, mat = s.pos, s.radius, s.mat
    y = pos[:, 1] - base
    d_mean = 2.0 * float(np.mean(r))
    width = s.width
    i, j, nvec, overlap, m = s.contact_pairs(with_mask=True)
    a, b = mat[i], mat[j]
    # Static contact forces on j from i: f_n n - f_t t (the kernel's force on i is -f_n n + f_t t).
    start, _, hist = s.live()
    fn = s.kn[a, b] * overlap
    ft = s.ks[a, b] * hist[: start[-1], 0][m] if s.tangential else np.zeros_like(fn)
    ft = np.clip(ft, -s.mu[a, b] * fn, s.mu[a, b] * fn)
    tx, ty = -nvec[:, 1], nvec[:, 0]
    fx, fy = fn * nvec[:, 0] - ft * tx, fn * nvec[:, 1] - ft * ty
    lx, ly = nvec[:, 0] * (r[i] + r[j] - overlap), nvec[:, 1] * (r[i] + r[j] - overlap)
    # Base contacts: branch from the contact point (height 0) up to the centre, force on the grain.
    wall = s.kn.shape[0] - 1
    w_overlap = r - y
    touching = w_overlap > 0.0
    wi = np.flatnonzero(touching)
    w_fn = s.kn[mat[wi], wall] * w_overlap[wi]
    w_ft = np.zeros_like(w_fn)
    if s.tangential:
        mu_w = s.mu[mat[wi], wall]
        w_ft = np.clip(s.ks[mat[wi], wall] * s.wall_hist[wi, 0], -mu_w * w_fn, mu_w * w_fn)

    # Windows.
    margin = margin_diameters * d_mean
    bulk = (margin, surface_height_m - margin)
    in_bulk = (y >= bulk[0]) & (y <= bulk[1])
    wall_count = touching.astype(np.int64)
    z_all = np.bincount(i, minlength=s.n) + np.bincount(j, minlength=s.n) + wall_count
    rattler = rattlers(s.n, i, j, wall_count)
    non_r = in_bulk & ~rattler
    live = ~rattler[i] & ~rattler[j]
    z_mech = np.bincount(i[live], minlength=s.n) + np.bincount(j[live], minlength=s.n) + wall_count

    def describe(window, sel):
        phi = packing_fraction(y, r, width, *window)
        n_sel = int(np.sum(sel))
        share = clipped_area(y, r, *window) / (math.pi * r * r)  # each grain's part in the window
        volume = width * (window[1] - window[0]) * thickness_m
        return {
            "window_m": [float(window[0]), float(window[1])],
            "packing_fraction": phi,
            "bulk_density_kg_m3": float(np.sum(s.mass * share) / volume) if volume > 0 else float("nan"),
            "void_ratio": (1.0 - phi) / phi if phi > 0 else float("nan"),
            "coordination_number": float(np.mean(z_all[sel])) if n_sel else float("nan"),
            "grains": n_sel,
        }

    out = describe(bulk, in_bulk)
    n_mech = int(np.sum(non_r))
    out["mechanical_coordination_number"] = float(np.mean(z_mech[non_r])) if n_mech else float("nan")
    out["rattler_fraction"] = float(np.mean(rattler[in_bulk])) if np.any(in_bulk) else float("nan")
    out["margin_diameters"] = margin_diameters
    out["mean_diameter_m"] = d_mean

    layers = []
    for k in range(n_layers):
        sel_k = mat == k
        if not sel_k.any():
            continue
        lo = float(y[sel_k].min()) + (margin if k == 0 else d_mean)
        hi = float(y[sel_k].max()) - (margin if k == n_layers - 1 else d_mean)
        sel = sel_k & (y >= lo) & (y <= hi)
        row = describe((lo, hi), sel) if hi > lo else {"window_m": None, "packing_fraction": float("nan")}
        row["layer"] = k + 1
        row["settled_top_m"] = float(np.max(y[sel_k] + r[sel_k]))
        layers.append(row)
    out["layers"] = layers

    # Stress and overburden in slabs from the base to the surface.
    h = slab_diameters * d_mean
    n_slabs = max(1, int(surface_height_m / h))
    y0 = np.arange(n_slabs) * h
    y1 = y0 + h
    sxx, syy = slab_stress(y0, y1, y[i], ly, fx, fy, lx, thickness_m, width)
    wxx, wyy = slab_stress(
        y0, y1, np.zeros(wi.size), y[wi], w_ft, w_fn, np.zeros(wi.size), thickness_m, width
    )
    sxx, syy = sxx + wxx, syy + wyy
    weight = s.mass * s.gravity
    over = np.array(
        [np.sum(weight * np.clip((y - lo) / (hi - lo), 0.0, 1.0)) for lo, hi in zip(y0, y1, strict=True)]
    ) / (width * thickness_m)
    in_slabs = (y0 >= bulk[0]) & (y1 <= bulk[1])
    out["stress_profile"] = {
        "slab_bottom_m": y0.tolist(),
        "slab_top_m": y1.tolist(),
        "sigma_v_kpa": (syy / 1e3).tolist(),
        "sigma_h_kpa": (sxx / 1e3).tolist(),
        "overburden_kpa": (over / 1e3).tolist(),
        "packing_fraction": [packing_fraction(y, r, width, lo, hi) for lo, hi in zip(y0, y1, strict=True)],
        "thickness_m": thickness_m,
    }
    if in_slabs.any():
        vertical = float(np.sum(syy[in_slabs]))
        out["k0"] = float(np.sum(sxx[in_slabs])) / vertical if vertical > 0 else float("nan")
        weight_in = float(np.sum(over[in_slabs]))
        out["stress_over_overburden"] = (
            float(np.sum(syy[in_slabs])) / weight_in if weight_in > 0 else float("nan")
        )
    else:
        out["k0"] = out["stress_over_overburden"] = float("nan")
    out["settled_height_m"] = float(surface_height_m)
    return out
