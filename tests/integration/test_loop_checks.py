"""The stepping loop's own checks and its progress output, with stand-in FMUs."""

import io
import math

from master.cosim.loop import Loop
from master.cosim.progress import Progress
from master.cosim.scene import plan_from_dict


def test_a_non_finite_signal_stops_the_run_and_names_itself():
    plan = plan_from_dict({"run": {"duration_s": 0.01}, "structure": {}})
    loop = Loop(plan, ("node4.displacement",), progress=False)
    state = {"k": 0}

    def step(t, h, a, a_x):
        state["k"] += 1

    def get():
        return {"node4.displacement": math.nan if state["k"] == 4 else 1.0}

    complete, message, interrupted = loop.run(None, None, [(step, get)])
    assert not complete and not interrupted
    assert message == "signal node4.displacement = nan is not finite at t = 0.004 s"
    res = loop.result(complete, message)
    assert res.time_s.size == 4  # t = 0 .. 0.003 recorded; the bad step is not
    assert all(math.isfinite(v) for v in res.signals["node4.displacement"])


def test_progress_writes_lines_not_carriage_returns_into_a_log():
    log = io.StringIO()  # not a terminal
    p = Progress(1.0, True, stream=log, every_s=0.0)
    for k in range(1, 5):
        p(k * 0.25)
    text = log.getvalue()
    assert "\r" not in text and text.count("\n") == 4
    assert text.splitlines()[-1].startswith("100.0 %")
