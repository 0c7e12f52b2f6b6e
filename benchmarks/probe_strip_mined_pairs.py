"""Probe (issue 17 item 1): SIMD across pairs, the pair pass strip-mined, against the scalar loop.

    python benchmarks/probe_strip_mined_pairs.py [--rounds 5] [--reps 2000]

LLVM does not vectorise the pass's pair loop (its loads are gathers through the pair's j, its
stores scatters). Strip-mined, a block of BLOCK pairs is gathered into contiguous buffers (the
pair's relative position and velocity, radii, coefficients, spring), the contact law runs over
the block as one loop that LLVM vectorises (AVX2 here, 4 pairs a vector; checked in the IR:
`<4 x double>` and `llvm.sqrt.v4f64`; a max() reduction in that loop stops the vectoriser, so
the overlap ratio is stored and reduced later), and a third loop adds each pair's force into
grain i's sums and j's row. Both variants are the tangential, non-rolling pass of the default
scene without the base contact and the finish (they are the same in both), on the resting
default deposit after 200 shaken steps; the forces agree to round-off (printed).
``scalar_pass`` is a copy of the committed pass's loop (soil_fmu.kernels._grain_contacts and
_contact, tangential case), not a call of it, so that both sides compile with the same
arguments and flags. Pass only, ns per grain, best of ``--rounds`` alternated rounds of
``--reps`` passes in one process.
"""

import argparse
import math
import time

import numpy as np
from numba import njit, uint64

from soil_fmu import kernels as K
from soil_fmu.config import SoilConfig
from soil_fmu.model import SoilModel

FM = K.CONTACT_FASTMATH


@njit(cache=False, error_model="numpy", fastmath=FM)
def scalar_pass(S, A, nb_start, nb_j, nb_hist, nb_coef, width, dt, n):
    inv_w = 1.0 / width
    half_w = 0.5 * width
    max_ratio = 0.0
    n_contacts = 0
    for i_ in range(n):
        i = uint64(i_)
        xi, yi = S[i, 0], S[i, 1]
        vxi, vyi = S[i, 2], S[i, 3]
        wi, ri = S[i, 4], S[i, 5]
        fxi = 0.0
        fyi = 0.0
        tqi = 0.0
        for p_ in range(nb_start[i], nb_start[i + uint64(1)]):
            p = uint64(p_)
            j = uint64(nb_j[p])
            dx = S[j, 0] - xi
            if dx > half_w or dx < -half_w:
                dx -= width * math.floor(dx * inv_w + 0.5)
            dy = S[j, 1] - yi
            rj = S[j, 5]
            d2 = dx * dx + dy * dy
            rs = ri + rj
            if d2 >= rs * rs:
                nb_hist[p, 0] = 0.0
                continue
            d = math.sqrt(d2)
            inv_d = 1.0 / d
            overlap = rs - d
            nx = dx * inv_d
            ny = dy * inv_d
            vrx = S[j, 2] - vxi
            vry = S[j, 3] - vyi
            wsum = wi * ri + S[j, 4] * rj
            kn = nb_coef[p, 1]
            cn = nb_coef[p, 0]
            ks = nb_coef[p, 2]
            slip = nb_coef[p, 3]
            vn = vrx * nx + vry * ny
            fn = kn * overlap - cn * vn
            if fn < 0.0:
                fn = 0.0
            fx = -fn * nx
            fy = -fn * ny
            tx, ty = -ny, nx
            vt = vrx * tx + vry * ty - wsum
            s_cap = slip * fn
            s = min(max(nb_hist[p, 0] + vt * dt, -s_cap), s_cap)
            ft = ks * s
            nb_hist[p, 0] = s
            fx += ft * tx
            fy += ft * ty
            fxi += fx
            fyi += fy
            A[j, 0] -= fx
            A[j, 1] -= fy
            tqi += ri * ft
            A[j, 2] += rj * ft
            n_contacts += 1
            rmin = min(ri, rj)
            if overlap > max_ratio * rmin:
                max_ratio = overlap / rmin
        A[i, 0] += fxi
        A[i, 1] += fyi
        A[i, 2] += tqi
    return max_ratio, n_contacts


BLOCK = 256


@njit(cache=False, error_model="numpy", fastmath=FM)
def _compute(m, dxa, dya, rsa, vxa, vya, wa, rma, cna, kna, ksa, mua, ha, fxa, fya, fta, dt):
    nc = 0.0
    for k in range(m):
        dx = dxa[k]
        dy = dya[k]
        rs = rsa[k]
        d2 = dx * dx + dy * dy
        touch = d2 < rs * rs
        d = math.sqrt(d2)
        inv_d = 1.0 / d
        overlap = rs - d
        nx = dx * inv_d
        ny = dy * inv_d
        vrx = vxa[k]
        vry = vya[k]
        vn = vrx * nx + vry * ny
        fn = max(kna[k] * overlap - cna[k] * vn, 0.0)
        vt = vry * nx - vrx * ny - wa[k]
        s_cap = mua[k] * fn  # mu / k_s (kernels.PAIR_SLIP) times fn
        s = min(max(ha[k] + vt * dt, -s_cap), s_cap)
        ftc = ksa[k] * s
        ha[k] = s if touch else 0.0
        fxa[k] = (-fn * nx - ftc * ny) if touch else 0.0
        fya[k] = (-fn * ny + ftc * nx) if touch else 0.0
        fta[k] = ftc if touch else 0.0
        nc += 1.0 if touch else 0.0
        rma[k] = overlap / rma[k] if touch else 0.0
    return nc


@njit(cache=False, error_model="numpy", fastmath=FM)
def strip_pass(S, A, nb_start, nb_j, nb_hist, nb_coef, width, dt, n, G, F):
    inv_w = 1.0 / width
    half_w = 0.5 * width
    max_ratio = 0.0
    n_contacts = 0.0
    g0 = 0
    while g0 < n:
        p0 = nb_start[g0]
        g1 = g0
        while g1 < n and nb_start[g1 + 1] - p0 <= BLOCK:
            g1 += 1
        if g1 == g0:
            g1 = g0 + 1
        p1 = nb_start[g1]
        for i_ in range(g0, g1):
            i = uint64(i_)
            xi, yi = S[i, 0], S[i, 1]
            vxi, vyi = S[i, 2], S[i, 3]
            wi, ri = S[i, 4], S[i, 5]
            wri = wi * ri
            for p_ in range(nb_start[i], nb_start[i + uint64(1)]):
                p = uint64(p_)
                k = p - uint64(p0)
                j = uint64(nb_j[p])
                dx = S[j, 0] - xi
                if dx > half_w or dx < -half_w:
                    dx -= width * math.floor(dx * inv_w + 0.5)
                rj = S[j, 5]
                G[0, k] = dx
                G[1, k] = S[j, 1] - yi
                G[2, k] = ri + rj
                G[3, k] = S[j, 2] - vxi
                G[4, k] = S[j, 3] - vyi
                G[5, k] = wri + S[j, 4] * rj
                G[6, k] = min(ri, rj)
                G[7, k] = nb_coef[p, 0]
                G[8, k] = nb_coef[p, 1]
                G[9, k] = nb_coef[p, 2]
                G[10, k] = nb_coef[p, 3]
                G[11, k] = nb_hist[p, 0]
        m = p1 - p0
        n_contacts += _compute(
            m, G[0], G[1], G[2], G[3], G[4], G[5], G[6], G[7], G[8], G[9], G[10], G[11], F[0], F[1], F[2], dt
        )
        for i_ in range(g0, g1):
            i = uint64(i_)
            ri = S[i, 5]
            fxi = 0.0
            fyi = 0.0
            tqi = 0.0
            for p_ in range(nb_start[i], nb_start[i + uint64(1)]):
                p = uint64(p_)
                k = p - uint64(p0)
                j = uint64(nb_j[p])
                fx = F[0, k]
                fy = F[1, k]
                ft = F[2, k]
                nb_hist[p, 0] = G[11, k]
                max_ratio = max(max_ratio, G[6, k])
                fxi += fx
                fyi += fy
                A[j, 0] -= fx
                A[j, 1] -= fy
                tqi += ri * ft
                A[j, 2] += S[j, 5] * ft
            A[i, 0] += fxi
            A[i, 1] += fyi
            A[i, 2] += tqi
        g0 = g1
    return max_ratio, n_contacts


def setup(grains=4000):
    model = SoilModel(SoilConfig.from_parameters({"n_grains": grains, "threads": 1}))
    s = model.system
    s.set_threads(1, chunks=1)
    s.chooser = None
    dt, w = model.dt_s, 2 * np.pi * 20.0
    s.run(200, 0.0, dt, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, w)
    S = np.zeros((s.n, K.PACK_COLUMNS))
    K.pack_grains(s.grains(), S)
    start, j, hist, coef = s.pairs()
    return s, S, start, j, hist, coef, dt, s.width


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--reps", type=int, default=2000)
    args = ap.parse_args()
    s, S, start, j, hist, coef, dt, width = setup()
    n = s.n
    m = start[n]
    print(
        f"{n} grains, {m} listed pairs ({m / n:.2f} a grain), tangential {s.tangential}, rolling {s.rolling}"
    )
    G = np.zeros((12, BLOCK + 24))  # rows padded: 2 KB apart they share L1 sets (512 pairs: 0.29x)
    F = np.zeros((4, BLOCK + 24))
    A1 = np.zeros((n, 4))
    h1 = hist.copy()
    r1 = scalar_pass(S, A1, start, j, h1, coef, width, dt, n)
    A2 = np.zeros((n, 4))
    h2 = hist.copy()
    r2 = strip_pass(S, A2, start, j, h2, coef, width, dt, n, G, F)
    print(f"contacts {r1[1]} / {int(r2[1])}; largest overlap ratio {r1[0]:.6g} / {r2[0]:.6g}")
    print(
        f"forces: max |dA| / max |A| = {np.abs(A1 - A2).max() / np.abs(A1).max():.2e}; springs "
        f"{np.abs(h1 - h2).max() / np.abs(h1).max():.2e}"
    )
    llvm = _compute.inspect_llvm(_compute.signatures[0])
    print(
        f"vectorised contact loop: {llvm.count('<4 x double>')} <4 x double> values, "
        f"{llvm.count('sqrt.v4f64')} vector sqrt"
    )
    best = {"scalar": 1e9, "strip-mined": 1e9}
    for _ in range(args.rounds):
        for name in best:
            A = np.zeros((n, 4))
            h = hist.copy()
            t0 = time.perf_counter()
            if name == "scalar":
                for _ in range(args.reps):
                    scalar_pass(S, A, start, j, h, coef, width, dt, n)
            else:
                for _ in range(args.reps):
                    strip_pass(S, A, start, j, h, coef, width, dt, n, G, F)
            best[name] = min(best[name], (time.perf_counter() - t0) / args.reps / n * 1e9)
    for k, v in best.items():
        print(f"{k:12s} {v:6.2f} ns a grain (the pair pass only, best of {args.rounds})")
    print(f"strip-mined speed / scalar: {best['scalar'] / best['strip-mined']:.3f}")


if __name__ == "__main__":
    main()
