"""Records users have (issue 12): PEER NGA .AT2, two columns with units, window and scale."""

import numpy as np
import pytest

from sandframe_common.errors import ConfigError
from sandframe_common.records import G, read_record

AT2 = """PEER NGA STRONG MOTION DATABASE RECORD
Synthetic test record, not an earthquake
ACCELERATION TIME SERIES IN UNITS OF G
NPTS=   10, DT=   .0100 SEC
  .1000E-01  .2000E-01 -.3000E-01  .4000E-01  .5000E-01
 -.6000E-01  .7000E-01  .8000E-01 -.9000E-01  .1000E+00
"""
VALUES_G = np.array([0.01, 0.02, -0.03, 0.04, 0.05, -0.06, 0.07, 0.08, -0.09, 0.1])


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_an_at2_record_is_read_in_g_at_its_time_step(tmp_path):
    t, a = read_record(_write(tmp_path, "rec.AT2", AT2))
    np.testing.assert_allclose(t, np.arange(10) * 0.01)
    np.testing.assert_allclose(a, VALUES_G * G)


def test_the_older_at2_header_and_any_file_name(tmp_path):
    old = AT2.replace("NPTS=   10, DT=   .0100 SEC", "   10    .0100    NPTS, DT")
    t, a = read_record(_write(tmp_path, "rec.txt", old))
    assert t[-1] == pytest.approx(0.09) and a[0] == pytest.approx(0.01 * G)


def test_an_at2_file_that_disagrees_with_its_header_is_refused(tmp_path):
    short = AT2.replace(" .1000E+00\n", "\n")
    with pytest.raises(ConfigError, match="holds 9 accelerations but its header \\(line 4\\) says NPTS = 10"):
        read_record(_write(tmp_path, "a.AT2", short))
    bad = AT2.replace("-.6000E-01", "-.60x0E-01")
    with pytest.raises(ConfigError, match="line 6 .* holds '-.60x0E-01', not a number"):
        read_record(_write(tmp_path, "b.AT2", bad))


@pytest.mark.parametrize(
    ("header", "t_factor", "a_factor"),
    [("time [s], acceleration [g]", 1.0, G), ("t [ms], a [cm/s2]", 1e-3, 0.01), ("time, acceleration", 1, 1)],
)
def test_two_columns_with_a_units_line(tmp_path, header, t_factor, a_factor):
    t, a = read_record(_write(tmp_path, "r.csv", f"{header}\n0, 1.0\n2, -2.0\n4, 0.5\n"))
    np.testing.assert_allclose(t, np.array([0, 2, 4]) * t_factor)
    np.testing.assert_allclose(a, np.array([1.0, -2.0, 0.5]) * a_factor)


def test_an_unknown_unit_is_refused_with_its_line(tmp_path):
    with pytest.raises(ConfigError, match="line 2: units \\[s\\], \\[ft/s2\\]"):
        read_record(_write(tmp_path, "r.csv", "# a comment\ntime [s], acceleration [ft/s2]\n0, 1\n1, 2\n"))


def test_window_and_scale(tmp_path):
    path = _write(tmp_path, "rec.AT2", AT2)
    t, a = read_record(path, scale=2.0, start_s=0.03, end_s=0.06)
    np.testing.assert_allclose(t, [0.0, 0.01, 0.02, 0.03], atol=1e-12)  # the window starts at t = 0
    np.testing.assert_allclose(a, 2.0 * G * VALUES_G[3:7])
    with pytest.raises(ConfigError, match="1 sample\\(s\\) in the window"):
        read_record(path, start_s=0.09)
    with pytest.raises(ConfigError, match="record_scale = 0.0 is not allowed"):
        read_record(path, scale=0.0)
    with pytest.raises(ConfigError, match="record window \\[0.05, 0.02\\] s is not allowed"):
        read_record(path, start_s=0.05, end_s=0.02)


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("", r"holds 0 sample"),
        ("0.0, 1.0\n", r"holds 1 sample"),
        ("0.0\n0.1\n", r"line 1 has 1 column"),
        ("0.0 1.0\n0.2 1.0\n0.1 1.0\n", r"line 3: time 0.1 s goes back from the previous 0.2 s"),
        ("0.0 1.0\n0.0 2.0\n", r"line 2: time 0.0 s repeats the previous 0.0 s"),
        ("# t a\ntime, acc\n0 1\n0.1 nan\n", r"line 4: .* expected finite numbers"),
        ("0 1\n0.1 x\n", r"line 2 \('0.1 x'\) is not two numbers"),
    ],
)
def test_bad_record_files_are_refused_with_the_line(text, pattern, tmp_path):
    path = tmp_path / "rec.csv"
    path.write_text(text)
    with pytest.raises(ConfigError, match=pattern):
        read_record(path)


def test_record_reader_refuses_a_folder_and_a_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="is a directory"):
        read_record(tmp_path)
    with pytest.raises(ConfigError, match="cannot be read"):
        read_record(tmp_path / "nope.csv")


def test_integration_from_rest_is_the_exact_one_of_a_piecewise_linear_acceleration():
    # a = cos(w t): v = sin(w t) / w, d = (1 - cos(w t)) / w^2; at 2000 samples a period the
    # piecewise-linear interpolation errs by about (w dt)^2 / 12 = 8.2e-7 of each amplitude (1/w
    # and 2/w^2): asserted within twice that
    from sandframe_common.records import integrate_from_rest

    w = 2 * np.pi
    t = np.linspace(0.0, 3.0, 6001)
    v, d = integrate_from_rest(t, np.cos(w * t))
    np.testing.assert_allclose(v, np.sin(w * t) / w, rtol=0, atol=1.7e-6 / w)
    np.testing.assert_allclose(d, (1 - np.cos(w * t)) / w**2, rtol=0, atol=1.7e-6 * 2 / w**2)


def ground_record(tmp_path):
    """20 s of ground moving as v = 0.1 sin(2 pi t) m/s (a = 0.1 w cos(w t), d = 0.1 (1 - cos) / w
    m: at most 0.032 m): at t = 6.8 s the ground moves at -0.095 m/s."""
    w = 2 * np.pi
    t = np.arange(0.0, 20.0 + 1e-9, 0.005)
    path = tmp_path / "ground.csv"
    path.write_text(
        "time [s], acceleration [m/s2]\n" + "".join(f"{x:.4f}, {0.1 * w * np.cos(w * x):.9g}\n" for x in t)
    )
    return path


def test_a_window_started_from_rest_drifts_and_the_scene_says_so_with_the_choices(tmp_path):
    from master.cosim.scene import plan_from_dict
    from sandframe_common.records import integrate_from_rest, read_record, window_drift

    path = ground_record(tmp_path)
    drift = window_drift(path, start_s=6.8)
    assert drift["ground_velocity_at_start_m_s"] == pytest.approx(0.1 * np.sin(2 * np.pi * 6.8), rel=1e-3)
    assert drift["ground_peak_displacement_m"] == pytest.approx(0.2 / (2 * np.pi), rel=1e-3)
    # from rest the window's base runs off as v0 t: 0.095 m/s over 13.2 s, about 1.25 m
    assert drift["base_peak_displacement_m"] == pytest.approx(0.0951 * 13.2, rel=0.05)
    scene = {"run": {"duration_s": 10.0}, "structure": {},
             "bedrock": {"kind": "record", "record_file": str(path), "record_start_s": 6.8}}  # fmt: skip
    said = " ".join(plan_from_dict(scene).warnings)
    assert "starts the base from rest at record_start_s = 6.8 s" in said and "record_baseline = true" in said
    # baseline-corrected: 95 % of the drift is gone (what is left, about 4 % of v0 x 13.2 s, lies
    # near the window's start), the base within 3x the ground's own amplitude, and no warning
    t, a = read_record(path, start_s=6.8, baseline=True)
    _, d = integrate_from_rest(t, a)
    assert np.max(np.abs(d)) < 0.06 * drift["base_peak_displacement_m"]
    assert np.max(np.abs(d)) < 3 * drift["ground_peak_displacement_m"]
    corrected = {**scene, "bedrock": {**scene["bedrock"], "record_baseline": True}}
    assert not any("from rest" in w for w in plan_from_dict(corrected).warnings)
    # tapered: the window's acceleration starts and ends at 0, but the drift stays, and is said
    t, a = read_record(path, start_s=6.8, taper_s=1.0)
    assert a[0] == 0.0 and a[-1] == 0.0
    tapered = {**scene, "bedrock": {**scene["bedrock"], "record_taper_s": 1.0}}
    assert any("from rest" in w for w in plan_from_dict(tapered).warnings)
    with pytest.raises(
        ConfigError, match="record_taper_s = 9.0 is not allowed: expected 0 <= record_taper_s"
    ):
        read_record(path, start_s=6.8, taper_s=9.0)
