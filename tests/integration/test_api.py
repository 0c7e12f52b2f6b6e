"""The public Python API (`import sandframe`) as a notebook uses it: scenes from a name, a file
or a dict; runs kept in memory or written; results as tables; studies without a folder."""

import tomllib
import warnings

import numpy as np
import pytest

import sandframe
from master.cli import main
from tests.deposits import SMALL_SOIL

# A structure on bedrock: no soil FMU, a 0.05 s run takes well under a second.
FRAME = {
    "run": {"duration_s": 0.05, "step_s": 1e-3},
    "bedrock": {"kind": "displacement", "amplitude": 1e-4, "frequency_hz": 20.0},
    "structure": {"structure_kind": "frame", "storey_crack_depth_ratios": 0.6},
}


def test_a_scene_loads_from_a_name_a_file_and_a_dict_and_is_refused_by_key(tmp_path):
    assert sandframe.load_scene("default").name == "default"
    path = tmp_path / "mine.toml"
    path.write_text('[structure]\nstructure_kind = "column"\n')
    assert sandframe.load_scene(path).structure["structure_kind"] == "column"
    plan = sandframe.load_scene(FRAME, name="frame")
    assert plan.name == "frame" and plan.duration_s == 0.05
    with pytest.raises(sandframe.ConfigError, match=r"structure: poisson = 0.5 is not allowed"):
        sandframe.load_scene({"structure": {"poisson": 0.5}})
    with pytest.raises(sandframe.ConfigError, match=r"\[bedrok\] is not a known section \(did you mean"):
        sandframe.load_scene({"bedrok": {}, **FRAME})


def test_scene_warnings_are_python_warnings_of_their_own_category():
    above_nyquist = {**FRAME, "bedrock": {**FRAME["bedrock"], "frequency_hz": 600.0}}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sandframe.load_scene(above_nyquist)
    assert [w.category for w in caught] == [sandframe.SandframeWarning]
    assert "Nyquist" in str(caught[0].message)


def test_a_run_in_memory_returns_signals_with_units_and_a_table():
    calls = []
    result = sandframe.run(FRAME, progress=lambda t, total: calls.append((t, total)))
    assert result.complete and result.run_dir is None
    assert result.time_s.shape == (51,)
    assert result.time_s[-1] == pytest.approx(0.05)
    assert result.units["node4.displacement"] == "m" and result.units["bedrock_acceleration"] == "m/s2"
    # the callable gets (simulated time, duration) and hears of the end
    assert calls and calls[-1] == pytest.approx((0.05, 0.05))
    df = result.to_dataframe()
    assert df.index.name == "time_s" and len(df) == 51
    np.testing.assert_array_equal(
        df["node4.displacement [m]"].to_numpy(), result.signals["node4.displacement"]
    )
    # the bedrock's acceleration is A (2 pi f)^2 sin(2 pi f t) for a displacement A sin(2 pi f t);
    # the recorded signal is the step mean, within 1 % of the peak at h = 1 ms, f = 20 Hz
    peak = 1e-4 * (2 * np.pi * 20.0) ** 2
    assert result.summary["peak"]["bedrock_acceleration"] == pytest.approx(peak, rel=0.01)


def test_a_written_run_reads_back_the_same_and_records_a_dict_scene_as_toml(tmp_path):
    result = sandframe.run(FRAME, out=tmp_path, plots=False)
    assert result.run_dir.parent == tmp_path and result.run_dir.name.startswith("scene-")
    assert tomllib.loads((result.run_dir / "scene.toml").read_text()) == FRAME
    back = sandframe.read_run(result.run_dir)
    assert back.summary == result.summary
    for name, values in result.signals.items():  # results.csv keeps 10 significant digits
        np.testing.assert_allclose(back.signals[name], values, rtol=1e-9, atol=1e-12 * np.abs(values).max())
    # the same scene through the command line gives the same numbers
    assert main(["run", str(result.run_dir / "scene.toml"), "--out", str(tmp_path / "cli"), "--quiet",
                 "--no-plots"]) == 0  # fmt: skip
    (cli_dir,) = (tmp_path / "cli").iterdir()
    np.testing.assert_array_equal(sandframe.read_run(cli_dir).signals["node4.displacement"],
                                  back.signals["node4.displacement"])  # fmt: skip


def test_the_monolithic_reference_equals_the_cosimulation_of_a_structure_on_bedrock():
    # no soil: the bedrock twin drives the frame the same way in both modes, so they agree to round-off
    cosim = sandframe.run(FRAME)
    mono = sandframe.run(FRAME, monolithic=True)
    for name in cosim.signals:
        scale = max(np.abs(cosim.signals[name]).max(), 1e-30)
        np.testing.assert_allclose(mono.signals[name], cosim.signals[name], atol=1e-9 * scale)


def test_bad_arguments_are_refused_by_name():
    with pytest.raises(sandframe.ConfigError, match="progress = 'yes' is not allowed"):
        sandframe.run(FRAME, progress="yes")
    with pytest.raises(sandframe.ConfigError, match="checkpoints are written into the run folder"):
        sandframe.run(FRAME, checkpoint_every_s=0.01)
    with pytest.raises(sandframe.ConfigError, match="'rms' is not an option"):
        sandframe.deposit({"soil": SMALL_SOIL}, rms=0.1)
    with pytest.raises(sandframe.ConfigError, match="serial, client and workers exclude each other"):
        sandframe.study(FRAME, serial=True, workers=2)


def test_a_study_returns_its_members_as_a_table_without_an_output_folder():
    grid = {"structure.storey_crack_depth_ratios": ["0", "0.6"], "bedrock.amplitude": [1e-4, 2e-4]}
    done = []
    result = sandframe.study(FRAME, grid=grid, serial=True, plots=False,
                             progress=lambda k, n: done.append((k, n)))  # fmt: skip
    assert result.complete and result.out_dir is None
    assert len(result.members) == 4 and {m["status"] for m in result.members} == {"ok"}
    assert done[-1] == (4, 4)
    df = result.to_dataframe()
    by = {(r["structure.storey_crack_depth_ratios"], r["bedrock.amplitude"]): r for r in result.members}
    # linear frame: twice the input amplitude, twice the top floor's peak displacement (round-off)
    for ah in ("0", "0.6"):
        assert by[(ah, 2e-4)]["top_peak_displacement_m"] == pytest.approx(
            2 * by[(ah, 1e-4)]["top_peak_displacement_m"], rel=1e-9
        )
    assert set(df["status"]) == {"ok"} and len(df) == 4


def test_a_dict_scene_takes_numpy_numbers_and_refuses_what_toml_cannot_hold():
    # a notebook's numbers are numpy's: they were a TypeError from deep inside json
    plan = sandframe.load_scene(
        {**FRAME, "run": {"duration_s": np.float64(0.05), "output_interval_steps": np.int64(5)}}
    )
    assert plan.output_interval_steps == 5 and type(plan.output_interval_steps) is int
    with pytest.raises(
        sandframe.ConfigError, match=r"run.duration_s = \{0.1\} is not allowed: expected a number"
    ):
        sandframe.load_scene({**FRAME, "run": {"duration_s": {0.1}}})
    with pytest.raises(
        sandframe.ConfigError, match=r"scene = \['run'\] is not allowed: expected a scene file"
    ):
        sandframe.load_scene(["run"])


def test_every_command_has_its_api_function():
    # the command line only parses and calls these: each is public and documented
    import inspect

    commands = (
        "run", "resume", "study", "deposit", "reproduce", "merge_reproduce", "accuracy", "bench",
        "report", "identify", "build_fmus", "fmu_info", "export_ssp", "shipped_scenes", "read_run",
    )  # fmt: skip
    for name in commands:
        function = getattr(sandframe, name)
        assert inspect.getdoc(function), name
    frequencies = [10.52858368122494, 30.07755111609822, 45.975748992910454, 56.79535236390127]
    found = sandframe.identify(frequencies=frequencies)  # the damaged frame's own, exactly
    assert found["crack_depth_ratios"] == pytest.approx([0.6] * 4, abs=0.01)
