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
