"""What swaying costs the structure: one Newmark step of the axial chain alone, the sway alone and
both, in-process and through the FMU (fmpy doStep), for the paper's frame and the 10-element
cracked column. Alternated A/B/C repeats in one process, best of each compared.

    python benchmarks/bench_sway.py [--repeats 5]

"Both" should cost no more than the two alone (the sway is stepped only once its input is
non-zero: a vertical-only run pays nothing for it). The soil is untouched by the structure's
direction: its cost is in benchmarks/bench_direction.py.
"""

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from frame_fmu.config import StructureConfig  # noqa: E402
from frame_fmu.model import FrameModel  # noqa: E402
from master.cosim.component import Component  # noqa: E402
from master.fmu.build import FRAME, build_fmu  # noqa: E402

N, H = 5000, 1e-3
CASES = {"vertical": (1.0, 0.0), "horizontal": (0.0, 1.0), "both": (1.0, 1.0)}
STRUCTURES = {
    "frame": {"storey_crack_depth_ratios": (0.6,)},
    "column": {"structure_kind": "column", "column_crack_depth_ratio": 0.6},
}


def core_us(params, cv, ch) -> float:
    model = FrameModel(StructureConfig.from_parameters(params))
    t0 = time.perf_counter()
    for k in range(N):
        a = math.sin(0.1 * k)
        model.advance(k * H, H, cv * a, ch * a)
    return (time.perf_counter() - t0) / N * 1e6


def fmu_us(fmu: Path, params, cv, ch) -> float:
    text = {k: " ".join(map(str, v)) if isinstance(v, tuple) else v for k, v in params.items()}
    with Component(fmu, "frame", text) as comp:
        vr = comp.vr(["base_acceleration", "base_acceleration_x"])
        t0 = time.perf_counter()
        for k in range(N):
            a = math.sin(0.1 * k)
            comp.set_real(vr, [cv * a, ch * a], k * H)
            comp.do_step(k * H, H)
        return (time.perf_counter() - t0) / N * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    fmu = build_fmu(FRAME, Path(tempfile.mkdtemp()))
    for name, params in STRUCTURES.items():
        best = {(w, c): math.inf for w in ("core", "fmu") for c in CASES}
        for _ in range(args.repeats):
            for case, (cv, ch) in CASES.items():  # alternated: the machine's speed drifts
                best["core", case] = min(best["core", case], core_us(params, cv, ch))
                best["fmu", case] = min(best["fmu", case], fmu_us(fmu, params, cv, ch))
        for where in ("core", "fmu"):
            v, h, b = (best[where, c] for c in CASES)
            print(f"{name:6s} {where:4s}: vertical {v:7.1f} us, horizontal {h:7.1f} us, both {b:7.1f} us "
                  f"a step; both / (vertical + horizontal) = {b / (v + h):.3f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
