"""summary.json of a run: never complete with a NaN in it, always strict JSON."""

import json

import numpy as np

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
