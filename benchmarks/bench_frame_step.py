"""Cost of one frame doStep through fmpy vs the same step in-process (microseconds), and
through our shim (the FMU's Linux binary, master/fmu/shim.py) vs pythonfmu's binary alone.

python benchmarks/bench_frame_step.py [--repeats 5]

The shim comparison alternates the two FMUs in one process (A B A B ...) and compares best
with best, since this machine's speed drifts within minutes.
"""

import argparse
import os
import shutil
import sys
import tempfile
import time
import zipfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from frame_fmu.config import ColumnConfig, StructureConfig  # noqa: E402
from frame_fmu.model import FrameModel  # noqa: E402
from master.cosim.component import Component  # noqa: E402
from master.fmu.build import FRAME, build_fmu  # noqa: E402

N = 20000
H = 1e-3


def per_step_us(fn):
    t0 = time.perf_counter()
    for k in range(N):
        fn(k)
    return (time.perf_counter() - t0) / N * 1e6


def without_shim(fmu: Path) -> Path:
    """A copy of ``fmu`` whose Linux binary is pythonfmu's own (what the build made before)."""
    from master.fmu.binary import replace_members
    from master.fmu.shim import inner_name

    direct = fmu.with_name("direct") / fmu.name
    direct.parent.mkdir()
    shutil.copy(fmu, direct)
    inner = zipfile.ZipFile(fmu).read(f"binaries/linux64/{inner_name(FRAME.model_name)}")
    replace_members(direct, {f"binaries/linux64/{FRAME.model_name}.so": inner})
    return direct


def shim_cost(fmu: Path, repeats: int) -> None:
    best = {"shim": float("inf"), "pythonfmu binary": float("inf")}
    paths = {"shim": fmu, "pythonfmu binary": without_shim(fmu)}
    comps = {k: Component(p, k, {}).__enter__() for k, p in paths.items()}
    for rep in range(repeats):
        for name, comp in comps.items():
            vr = comp.vr(["base_acceleration"])

            def fmi_step(k, comp=comp, vr=vr, k0=rep * N):  # time goes on without gaps
                comp.set_real(vr, [1.0])
                comp.do_step((k0 + k) * H, H)

            best[name] = min(best[name], per_step_us(fmi_step))
    print(f"\nfour-storey frame doStep, best of {repeats} alternated runs of {N} steps:")
    for name, t in best.items():
        print(f"  {name:<18}{t:8.2f} us")
    print(f"  shim / pythonfmu binary: {best['shim'] / best['pythonfmu binary']:.3f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    fmu = build_fmu(FRAME, Path(tempfile.mkdtemp()) / "CrackedFrame.fmu")
    cases = {
        "four-storey frame": ({}, StructureConfig()),
        "100-element column": (
            {"structure_kind": "column", "column_elements": 100},
            StructureConfig(kind="column", column=ColumnConfig(n_elements=100)),
        ),
    }
    print(f"{'case':<22}{'fmpy doStep [us]':>18}{'in-process [us]':>18}{'ratio':>8}")
    for name, (params, cfg) in cases.items():
        with Component(fmu, "bench", params) as comp:
            vr = comp.vr(["base_acceleration"])

            def fmi_step(k, comp=comp, vr=vr):
                comp.set_real(vr, [1.0])
                comp.do_step(k * H, H)

            t_fmu = per_step_us(fmi_step)
        model = FrameModel(cfg)
        t_core = per_step_us(lambda k, m=model: m.advance(k * H, H, 1.0))
        print(f"{name:<22}{t_fmu:>18.1f}{t_core:>18.1f}{t_fmu / t_core:>8.2f}")
    shim_cost(fmu, args.repeats)
    sys.stdout.flush()
    os._exit(0)  # see master.cli.main: pythonfmu's exit destructor


if __name__ == "__main__":
    main()
