"""A record drives only the time it covers: a run past its end or before its first sample is
refused by default (it used to be driven by zero motion and report complete), naming both
spans; record_pad = true asks for zero acceleration outside it. And the readers' edge cases."""

import numpy as np
import pytest

from master.cosim.bedrock import Bedrock
from master.cosim.scene import SceneError, plan_from_dict
from sandframe_common.errors import ConfigError
from sandframe_common.records import check_coverage, read_record
from soil_fmu.config import SoilConfig
from soil_fmu.model import SoilModel
from tests.deposits import SMALL_SOIL


def record(tmp_path, t0, t1, n=50, name="rec.csv"):
    t = np.linspace(t0, t1, n)
    path = tmp_path / name
    path.write_text("time [s], acceleration [m/s2]\n" + "".join(f"{a}, {np.sin(40 * a)}\n" for a in t))
    return path


def scene(path, duration, **bedrock):
    return {
        "run": {"duration_s": duration},
        "bedrock": {"kind": "record", "record_file": str(path), **bedrock},
        "structure": {},
    }


def test_a_record_shorter_than_the_run_is_refused_naming_both_spans(tmp_path):
    path = record(tmp_path, 0.0, 0.1)
    with pytest.raises(SceneError, match=r"covers t = 0 \.\. 0\.1 s but the run needs 0 \.\. 0\.2 s"):
        plan_from_dict(scene(path, 0.2))
    plan = plan_from_dict(scene(path, 0.2, record_pad=True))  # asked for: zero after its end
    assert plan.bedrock["record_pad"] is True


def test_a_record_that_starts_after_the_run_is_refused_with_the_window_that_fits(tmp_path):
    path = record(tmp_path, 5.0, 5.3)
    with pytest.raises(SceneError, match=r"covers t = 5 \.\. 5\.3 s .* set record_start_s = 5"):
        plan_from_dict(scene(path, 0.2))
    plan_from_dict(scene(path, 0.2, record_start_s=5.0))  # its window starts the run


def test_the_soil_core_refuses_a_step_beyond_its_record_and_keeps_its_state(tmp_path):
    path = record(tmp_path, 0.0, 0.004, n=5)
    params = {**SMALL_SOIL, "excitation_kind": "record", "record_file": str(path)}
    model = SoilModel(SoilConfig.from_parameters(params))
    for k in range(4):
        model.advance(k * 1e-3, 1e-3)
    before = model.get_state()
    with pytest.raises(
        ConfigError, match=r"covers t = 0 \.\. 0\.004 s but the run needs 0\.004 \.\. 0\.005 s"
    ):
        model.advance(4e-3, 1e-3)
    np.testing.assert_array_equal(model.system.pos, before["pos"])  # the refused step is undone
    padded = SoilModel(SoilConfig.from_parameters({**params, "record_pad": True}))
    for k in range(6):
        padded.advance(k * 1e-3, 1e-3)  # zero acceleration after the end, as asked


def test_the_bedrock_twin_refuses_the_same_step():
    bed = Bedrock({"kind": "displacement", "amplitude": 4e-4, "frequency_hz": 20.0})
    bed.kind, bed.t_rec, bed.a_rec, bed.pad = "record", np.array([0.0, 0.01]), np.array([1.0, 1.0]), False
    assert bed.mean_acceleration(0.0, 0.01) == pytest.approx(1.0)
    with pytest.raises(ConfigError, match="run needs 0.01 .. 0.02 s"):
        bed.mean_acceleration(0.01, 0.02)


def test_check_coverage_accepts_round_off_at_the_ends():
    check_coverage(np.array([0.0, 0.1 * 3]), 0.30000000000000004)  # 3 x 0.1 in floating point


def test_a_byte_order_mark_does_not_cost_the_first_line(tmp_path):
    # A spreadsheet's UTF-8 CSV starts with a BOM; it made the first line a "header" and lost it.
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf0.0, 1.0\n0.01, 2.0\n0.02, 3.0\n")
    t, a = read_record(path)
    np.testing.assert_array_equal(t, [0.0, 0.01, 0.02])
    np.testing.assert_array_equal(a, [1.0, 2.0, 3.0])


def test_an_at2_header_with_a_bad_dt_is_refused_as_an_at2_not_as_a_csv(tmp_path):
    path = tmp_path / "bad.AT2"
    path.write_text("PEER NGA\nrecord\nACCELERATION TIME SERIES IN UNITS OF G\nNPTS=   10, DT=   .0x0 SEC\n"
                    "0.1 0.2 0.3 0.4 0.5\n0.1 0.2 0.3 0.4 0.5\n")  # fmt: skip
    with pytest.raises(ConfigError, match=r"line 4 .* PEER AT2 header whose NPTS and DT do not read"):
        read_record(path)
