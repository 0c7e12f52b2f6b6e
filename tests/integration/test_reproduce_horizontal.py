"""`sandframe reproduce --direction horizontal` as a user runs it (the quick deposit, short)."""

import json

import pytest

from master.cli import main
from master.studies.reproduce.horizontal import COLUMN_RATIOS_X, PEAK_ACCELERATION_G, bedrock_x, table_x


def test_the_horizontal_input_is_0_05_g_at_the_papers_frequency_and_the_column_stops_at_0_6():
    b = bedrock_x()
    w = 2 * 3.141592653589793 * b["frequency_hz"]
    assert b["amplitude"] * w**2 == pytest.approx(PEAK_ACCELERATION_G * 9.80665)
    assert b["frequency_hz"] == 20.0 and max(COLUMN_RATIOS_X) == pytest.approx(0.6)


def test_the_table_puts_the_vertical_row_beside_the_horizontal_one():
    row = {
        "trend": "dense vs loose, damaged frame peak disp. [%]",
        "mean": -50.0,
        "ci_low": -60.0,
        "ci_high": -40.0,
    }
    out = {"seeds": 2, "seed_list": [1, 2], "duration_s": 3.0, "input": {"description": "0.05 g"},
           "rows": [{**row, "mean": 12.0}], "bedrock_only": {"frame_damaged_vs_intact_bedrock_pct": -8.0},
           "sway_frequencies_hz": {}, "strain_warning": ""}  # fmt: skip
    text = table_x(out, {"rows": [row]})
    assert "| dense vs loose, damaged frame peak disp. [%] | 12 [-60, -40] | -50 [-60, -40] |" in text


@pytest.mark.slow  # four runs through the FMUs (about 30 s with the build): .ci/run runs it
def test_reproduce_horizontal_quick_end_to_end(tmp_path, capsys):
    out = tmp_path / "rx"
    assert main(["reproduce", "--direction", "horizontal", "--quick", "--duration", "0.3", "--out", str(out),
                 "--serial", "--quiet"]) == 0  # fmt: skip
    printed = capsys.readouterr().out
    assert "peak mean shear strain of the deposit, dense" in printed
    data = json.loads((out / "reproduce-horizontal.json").read_text())
    assert data["direction"] == "horizontal" and data["seed_list"] == [1]
    strain = [r for r in data["rows"] if r["trend"].startswith("peak mean shear strain")]
    assert len(strain) == 3 and all(0.0 < r["mean"] < 1e-2 for r in strain)
    assert data["sway_frequencies_hz"]["frame_damaged"][0] < data["sway_frequencies_hz"]["frame_intact"][0]
