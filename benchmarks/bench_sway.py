"""What swaying costs the structure: a communication step of the structure responding axially
alone, of its sway core alone and of both, in-process and through the FMU (fmpy doStep), for the
paper's frame and the 10-element cracked column. Alternated repeats in one process, best of each.

    python benchmarks/bench_sway.py [--repeats 5]

"Both" should cost no more than the two alone: both / (axial + sway) <= 1 (the model steps its
axial chain always and its sway once the horizontal input is non-zero, so a vertical-only run
pays nothing for the sway). The soil is untouched by the structure's direction: its cost is in
benchmarks/bench_direction.py.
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
STRUCTURES = {
    "frame": {"storey_crack_depth_ratios": (0.6,)},
    "column": {"structure_kind": "column", "column_crack_depth_ratio": 0.6},
}


def axial_us(params) -> float:
    """The model stepped with the vertical input only (its sway is never stepped)."""
    model = FrameModel(StructureConfig.from_parameters(params))
    t0 = time.perf_counter()
    for k in range(N):
        model.advance(k * H, H, math.sin(0.1 * k), 0.0)
    return (time.perf_counter() - t0) / N * 1e6


def sway_us(params) -> float:
    """The sway alone as a model of it alone would step it: the step, its finite check, taken
    (no axial chain)."""
    model = FrameModel(StructureConfig.from_parameters(params))
    sw, n_sub = model.sway_integrator, model.substeps(H)
    t0 = time.perf_counter()
    for k in range(N):
        state = sw.step(math.sin(0.1 * k), H, n_sub)
        if math.isfinite(state.sum()):
            sw.commit(state)
    return (time.perf_counter() - t0) / N * 1e6


def both_us(params) -> float:
    model = FrameModel(StructureConfig.from_parameters(params))
    t0 = time.perf_counter()
    for k in range(N):
        a = math.sin(0.1 * k)
        model.advance(k * H, H, a, a)
    return (time.perf_counter() - t0) / N * 1e6


def fmu_us(fmu: Path, params, ch) -> float:
    text = {k: " ".join(map(str, v)) if isinstance(v, tuple) else v for k, v in params.items()}
    with Component(fmu, "frame", text) as comp:
        vr = comp.vr(["base_acceleration", "base_acceleration_x"])
        t0 = time.perf_counter()
        for k in range(N):
            a = math.sin(0.1 * k)
            comp.set_real(vr, [a, ch * a], k * H)
            comp.do_step(k * H, H)
        return (time.perf_counter() - t0) / N * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    fmu = build_fmu(FRAME, Path(tempfile.mkdtemp()) / f"{FRAME.model_name}.fmu")
    print(f"{N} steps of {H * 1e3:g} ms a timing, best of {args.repeats} alternated repeats [us a step]")
    for name, params in STRUCTURES.items():
        best = dict.fromkeys(("axial", "sway", "both", "fmu axial", "fmu both"), math.inf)
        for _ in range(args.repeats):  # alternated: the machine's speed drifts
            for key, f in (("axial", axial_us), ("sway", sway_us), ("both", both_us)):
                best[key] = min(best[key], f(params))
            best["fmu axial"] = min(best["fmu axial"], fmu_us(fmu, params, 0.0))
            best["fmu both"] = min(best["fmu both"], fmu_us(fmu, params, 1.0))
        ax, sw, both, fa, fb = best.values()
        print(f"{name:6s} core: axial {ax:6.1f}, sway {sw:6.1f}, both {both:6.1f}; "
              f"both / (axial + sway) = {both / (ax + sw):.3f}")  # fmt: skip
        print(f"{name:6s} FMU : axial {fa:6.1f}, both {fb:6.1f}; "
              f"both / (axial + sway core) = {fb / (fa + sw):.3f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
