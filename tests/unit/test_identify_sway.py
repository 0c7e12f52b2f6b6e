"""Identification in sway: storey stiffnesses and crack depths back from sway frequencies."""

import numpy as np
import pytest

import sandframe
from frame_fmu.config import StructureConfig
from frame_fmu.model import FrameModel
from master.analysis.identify import depth_for_ratio, identify_sway
from sandframe_common.errors import ConfigError


def sway_hz(depths, xi):
    params = {"storey_crack_depth_ratios": tuple(depths), "storey_crack_positions": (xi,)}
    return FrameModel(StructureConfig.from_parameters(params)).sway_modal.frequency_hz


def test_exact_frequencies_give_back_the_depths_at_the_known_position():
    truth, xi = (0.5, 0.0, 0.3, 0.0), 0.2
    result = identify_sway(sway_hz(truth, xi), {"storey_crack_positions": str(xi)}, bootstrap=40)
    assert result["fit"]["consistent"] and result["crack_position"] == xi
    for row, a in zip(result["storeys"], truth, strict=True):
        assert row["crack_depth_ratio"] == pytest.approx(a, abs=2e-3)
        lo, hi = row["crack_depth_ci"]
        assert (lo or 0.0) <= a + 2e-3 and (hi is None or hi >= a - 2e-3)


def test_depth_and_position_trade_off_and_mid_height_explains_nothing():
    storey = StructureConfig().frame.storeys[0]
    d0 = depth_for_ratio(storey, 0.0, 0.7)
    d1 = depth_for_ratio(storey, 0.2, 0.7)
    assert 0 < d0 < d1 <= 0.6  # nearer the inflection point a crack must be deeper
    assert depth_for_ratio(storey, 0.8, 0.7) == pytest.approx(d1, abs=1e-8)  # xi and 1 - xi alike
    assert depth_for_ratio(storey, 0.5, 0.9) is None
    assert depth_for_ratio(storey, 0.0, 0.1) is None  # softer than any a/d <= 0.6 makes it


def test_the_statement_lists_what_each_position_would_need():
    result = identify_sway(sway_hz((0.4, 0, 0, 0), 0.0), bootstrap=0)
    text = " ".join(result["identifiability"])
    assert "not told apart" in text and "at xi = 0.4" in text
    alt = result["storeys"][0]["depth_at_other_positions"]
    assert alt["0"] == pytest.approx(0.4, abs=2e-3) and (alt["0.4"] is None or alt["0.4"] > alt["0"])


def test_bad_input_is_refused_by_name():
    with pytest.raises(ConfigError, match="5 sway frequencies given; the frame has only 4"):
        identify_sway([1, 2, 3, 4, 5])
    with pytest.raises(ConfigError, match="crack_position = 1.5 is not allowed"):
        identify_sway([3.0], crack_position=1.5)
    with pytest.raises(ConfigError, match="bootstrap = 1 is not allowed"):
        identify_sway([3.0], bootstrap=1)


@pytest.mark.slow  # a 40 s run through the FMU (15 s): .ci/run runs it
def test_from_a_run_on_bedrock_shaken_sideways(tmp_path):
    """A user's path: white noise sideways into the damaged frame on bedrock (40 s, no soil),
    then identify from the run folder's floor accelerations. Three sway modes show (the fourth
    takes 0.04 % of the mass: base shaking does not excite it), so three frequencies for four
    storeys: the cracked storey is still found, the others are near intact."""
    scene = {
        "run": {"duration_s": 40.0, "step_s": 2e-3},
        "bedrock_x": {"kind": "white_noise", "amplitude": 0.5, "band_low_hz": 0.5, "band_high_hz": 40.0},
        "structure": {"storey_crack_depth_ratios": "0.5 0 0 0", "damping_ratio": 0.02},
    }
    sandframe.run(scene, out=tmp_path, progress=False)
    folder = next(tmp_path.iterdir())
    result = sandframe.identify(run=folder, direction="horizontal", modes=3, noise=0.01, bootstrap=40)
    f_true = sway_hz((0.5, 0, 0, 0), 0.0)[:3]
    # the spectral resolution (40 s in quarter-record segments: 0.1 Hz) and the peak's parabola
    np.testing.assert_allclose(result["estimate"]["frequencies_hz"], f_true, rtol=0.02)
    assert result["storeys"][0]["crack_depth_ratio"] == pytest.approx(0.5, abs=0.05)
    assert all(r["crack_depth_ratio"] < 0.2 for r in result["storeys"][1:])
    assert any("3 frequencies for 4 storey stiffnesses" in line for line in result["identifiability"])
    assert result["reference"]["crack_depth_ratios"] == [0.5, 0.0, 0.0, 0.0]


def test_the_command_line_writes_the_result_and_its_plot(tmp_path, capsys):
    from master.cli import main

    f = sway_hz((0.4, 0.0, 0.0, 0.0), 0.0)
    out = tmp_path / "new" / "id.json"  # a folder that does not exist yet
    args = ["identify", "--direction", "horizontal", "--frequencies", *map(str, f), "--bootstrap", "20",
            "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "storey 1: k/k0 = " in printed and "not told apart" in printed
    assert out.is_file() and out.with_suffix(".png").is_file()
    with pytest.raises(SystemExit):
        main(["identify", "--direction", "sideways", "--frequencies", "3"])
