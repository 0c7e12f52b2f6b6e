"""Write the shipped two-component synthetic earthquake as a pair of PEER .AT2 files.

    python tools/synthetic_record.py [--out master/scenes/records] [--seed 7]

What it is (documented, reproducible; no real event): band-limited Gaussian noise (4th-order
Butterworth band-pass 0.5-20 Hz, applied forward and back) under a Saragoni-Hart envelope
e(t) = (t / t_p)^b exp(b (1 - t / t_p)) peaking at t_p = 1.0 s with b = 2 (a build-up, a strong
phase, a decaying coda over 4 s), a 0.2 s cosine taper at each end and the mean velocity removed
so the base does not drift. The horizontal component (H1) peaks at 0.05 g - the dense deposit
the shipped scene drives stays near-linear there (docs/results/horizontal-level: mean shear
strain about 7e-5 under a 0.05 g harmonic at 20 Hz) - and the vertical (UP) is an
independent draw scaled to 2/3 of it, the usual vertical-to-horizontal ratio of far-field
records. 200 samples a second (DT = 0.005 s), the accelerations in g as PEER writes them.
"""

import argparse
from pathlib import Path

import numpy as np
import scipy.signal

DT_S = 0.005
DURATION_S = 4.0
BAND_HZ = (0.5, 20.0)
PEAK_H_G = 0.05
V_OVER_H = 2.0 / 3.0
T_PEAK_S, SHAPE = 1.0, 2.0
TAPER_S = 0.2


def component(rng, peak_g: float) -> np.ndarray:
    """One component's accelerations [g] at DT_S."""
    n = int(round(DURATION_S / DT_S)) + 1
    t = np.arange(n) * DT_S
    sos = scipy.signal.butter(4, BAND_HZ, btype="bandpass", fs=1.0 / DT_S, output="sos")
    noise = scipy.signal.sosfiltfilt(sos, rng.standard_normal(n))
    env = (t / T_PEAK_S) ** SHAPE * np.exp(SHAPE * (1.0 - t / T_PEAK_S))
    a = noise * env
    m = int(round(TAPER_S / DT_S))
    ramp = 0.5 * (1.0 - np.cos(np.pi * np.arange(m) / m))
    a[:m] *= ramp
    a[-m:] *= ramp[::-1]
    # no drift: remove the mean of the velocity's slope (a constant acceleration offset) and
    # taper again so the ends stay at rest
    v = np.cumsum(a) * DT_S
    a -= v[-1] / (n * DT_S)
    a[:m] *= ramp
    a[-m:] *= ramp[::-1]
    return a * (peak_g / np.max(np.abs(a)))


def write_at2(path: Path, title: str, acc_g: np.ndarray, dt_s: float) -> None:
    """A PEER NGA .AT2: four header lines (the fourth NPTS and DT), then 5 values a line in g."""
    lines = [
        "PEER NGA STRONG MOTION DATABASE RECORD (format only: a synthetic record, not an event)",
        title,
        "ACCELERATION TIME SERIES IN UNITS OF G",
        f"NPTS= {acc_g.size:7d}, DT= {dt_s:.4f} SEC",
    ]
    for k in range(0, acc_g.size, 5):
        lines.append("".join(f"{v:16.7E}" for v in acc_g[k : k + 5]))
    path.write_text("\n".join(lines) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--out", default=str(Path(__file__).resolve().parent.parent / "master" / "scenes" / "records")
    )
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    h = component(rng, PEAK_H_G)
    v = component(rng, V_OVER_H * PEAK_H_G)
    about = f"sandframe synthetic, seed {args.seed}: filtered noise 0.5-20 Hz, Saragoni-Hart envelope"
    write_at2(out / "synthetic_H1.AT2", f"{about}, horizontal H1 (peak {PEAK_H_G:g} g)", h, DT_S)
    write_at2(out / "synthetic_UP.AT2", f"{about}, vertical UP (peak {V_OVER_H * PEAK_H_G:.4g} g)", v, DT_S)
    print(f"wrote {out}/synthetic_H1.AT2 and synthetic_UP.AT2 ({h.size} samples at {DT_S} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
