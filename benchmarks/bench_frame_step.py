"""Cost of one frame doStep through fmpy vs the same step in-process (microseconds).

python benchmarks/bench_frame_step.py
"""

import os
import sys
import tempfile
import time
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


def main():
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
    sys.stdout.flush()
    os._exit(0)  # see master.cli.main: pythonfmu's exit destructor


if __name__ == "__main__":
    main()
