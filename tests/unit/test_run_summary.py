"""summary.json of a run: never complete with a NaN in it, always strict JSON."""

import json

import numpy as np
import pytest

from master.cosim.scene import plan_from_dict
from master.output.rundir import summary


def test_summary_of_a_result_with_nan_is_incomplete_and_valid_json():
    from master.cosim.loop import Result

    plan = plan_from_dict({"run": {"duration_s": 0.003}, "structure": {}})
    t = np.array([0.0, 0.001, 0.002, 0.003])
    res = Result(plan, t, {"node4.displacement": np.array([0.0, 1.0, np.nan, 2.0])})
    info = summary(res)
    assert info["complete"] is False and "node4.displacement" in info["message"]
    assert info["peak"]["node4.displacement"] is None
    json.loads(json.dumps(info, allow_nan=False))  # strict JSON: no NaN token


def test_the_steady_window_takes_f1_from_the_resonances_in_order_not_the_tallest_peak():
    # White noise through two modes in parallel: 20 Hz (zeta 0.05) and 90 Hz (zeta 0.01, the
    # taller |H1| peak: 1/(2 zeta) = 50 against 10). The run's f1 is the lower one; a steady
    # window sized from the tallest peak would wait 3 / (2 pi 90 0.01) = 0.53 s instead of
    # 3 / (2 pi 20 0.05) = 0.48 s, and label the third mode f1 (as summary.json once did).
    from scipy import signal

    from master.cosim.loop import Result

    dt, n = 1e-3, 8192
    rng = np.random.default_rng(3)
    base = rng.normal(0.0, 0.5, n)
    t = np.arange(n) * dt
    surface = base.copy()
    for f, z in ((20.0, 0.05), (90.0, 0.01)):
        w = 2 * np.pi * f
        sdof = signal.cont2discrete(([2 * z * w, w**2], [1, 2 * z * w, w**2]), dt, method="bilinear")
        surface += signal.lfilter(sdof[0].ravel(), sdof[1], base) - base
    plan = plan_from_dict({"run": {"duration_s": round(t[-1], 3)}, "structure": {}})
    res = Result(plan, t, {"surface_acceleration": surface, "bedrock_acceleration": base})
    info = summary(res)
    modes = info["site_response"]["resonances"]["resonances"]
    assert modes[0]["frequency_hz"] == pytest.approx(20.0, rel=0.05)  # f1: the lower mode
    tf = info["site_response"]["transfer_function"]
    tallest = tf["peak_frequency_hz_where_coherence_above_0.8"]
    assert tallest == pytest.approx(90.0, rel=0.05)  # the tallest peak is the other one
    assert info["steady"]["f1_hz"] == modes[0]["frequency_hz"]
