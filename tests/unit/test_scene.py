"""Scenes: keys, types and ranges refused with the key path before anything runs; warnings."""

import warnings
from pathlib import Path

import pytest

from master.cosim.scene import SceneError, plan_from_dict
from tests.deposits import SMALL_SOIL


def test_absurd_bedrock_amplitude_is_refused_before_running():
    with pytest.raises(SceneError, match=r"bedrock.amplitude = 1e\+300 .* at most 10000 m/s2"):
        plan_from_dict({"bedrock": {"amplitude": 1e300}, "structure": {}})


def test_structure_only_scene_reads_records_with_the_same_reader(tmp_path):
    (tmp_path / "bad.csv").write_text("0 1\n0 2\n")
    with pytest.raises(SceneError, match=r"bedrock.record_file = .* line 2: time 0.0 s repeats"):
        plan_from_dict(
            {"bedrock": {"kind": "record", "record_file": "bad.csv"}, "structure": {}}, base_dir=tmp_path
        )


def test_duration_that_is_not_a_whole_number_of_steps_is_refused():
    with pytest.raises(SceneError, match=r"run.duration_s = 0.0105 .* whole number of run.step_s = 0.001"):
        plan_from_dict({"run": {"duration_s": 0.0105}, "structure": {}})


def test_output_interval_longer_than_the_run_is_refused():
    with pytest.raises(SceneError, match=r"output_interval_steps = 50 .* a divisor of the run's 10 steps"):
        plan_from_dict({"run": {"duration_s": 0.01, "output_interval_steps": 50}, "structure": {}})


def test_input_above_nyquist_warns():
    plan = plan_from_dict({"bedrock": {"frequency_hz": 1e4, "amplitude": 1e-9}, "structure": {}})
    assert any("Nyquist frequency 1/(2 h) = 500 Hz" in w for w in plan.warnings)
    assert plan_from_dict({"structure": {}}).warnings == ()


def test_scene_reports_the_cores_range_with_the_key_path():
    # The scene once allowed poisson < 0.49 and the core < 0.5; now the core says it, once.
    with pytest.raises(
        SceneError, match=r"^structure: poisson = 0.5 is not allowed: expected 0 <= poisson < 0.5"
    ):
        plan_from_dict({"structure": {"poisson": 0.5}})
    plan_from_dict({"structure": {"poisson": 0.495}})  # the FMU's own range: accepted
    # A storey height of 0 passed the scene and failed inside the FMU; now before any FMU starts.
    with pytest.raises(SceneError, match=r"^structure: storey_heights_m = 0.0 .* \[0.01, 1000\] m"):
        plan_from_dict({"structure": {"storey_heights_m": [3.0, 0.0], "floor_masses_kg": [1e5, 1e5]}})


def test_scene_unknown_key_names_the_near_miss():
    with pytest.raises(SceneError, match=r"soil.n_grain is not a known key \(did you mean 'n_grains'\?\)"):
        plan_from_dict({"soil": {"n_grain": 10}})


def test_parameter_tables_and_configs_agree_on_defaults():
    # The FMU's defaults are the config's defaults: built from an empty mapping they are equal.
    from frame_fmu.config import StructureConfig
    from soil_fmu.config import SoilConfig

    assert StructureConfig.from_parameters({}) == StructureConfig()
    assert SoilConfig.from_parameters({}) == SoilConfig()


def test_no_warning_for_a_plain_scene():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plan_from_dict({"soil": SMALL_SOIL, "structure": {}})


def test_an_output_interval_that_does_not_divide_the_run_is_refused_before_it_runs():
    # It used to compute the whole run and then report it as failed (the end was not recorded).
    with pytest.raises(SceneError, match=r"output_interval_steps = 3 .* a divisor of the run's 10 steps"):
        plan_from_dict({"run": {"duration_s": 0.01, "output_interval_steps": 3}, "structure": {}})
    plan_from_dict({"run": {"duration_s": 0.01, "output_interval_steps": 5}, "structure": {}})


@pytest.mark.parametrize(
    ("data", "message"),
    [
        # 1e9 DEM steps per communication step (Ctrl-C went unanswered for 30 s)
        ({"soil": {"dt_s": 1e-12}, "structure": {}}, r"asks for 1e\+09 DEM steps per communication step"),
        # 1e15 communication steps (a numpy traceback asking for 7 PiB once): refused by their
        # count before anything else is estimated, naming the step
        (
            {"run": {"duration_s": 1e12}, "structure": {}},
            r"run.step_s = 0.001 s is not allowed: .* 1e\+15 communication steps; expected at most 1e\+09",
        ),
        # a recording of 1e8 samples of 14 signals: 11 GiB held in memory
        ({"run": {"duration_s": 1e5}, "structure": {}}, r"needs 11\.\d GiB; expected at most 4 GiB"),
        # 6000 s of the paper's deposit (1.2e12 grain-steps at the default step, over 10 hours
        # here): said, with the way to ask for it anyway
        (
            {
                "run": {"duration_s": 6000, "output_interval_steps": 1000},
                "soil": {"n_grains": 4000},
                "structure": {},
            },
            r"at least 1\.\d+e\+12 grain-steps .* raise run.max_grain_steps",
        ),
    ],
)
def test_work_that_cannot_finish_or_fit_is_refused_naming_the_estimate(data, message):
    with pytest.raises(SceneError, match=message):
        plan_from_dict(data)


def test_a_long_run_asked_for_explicitly_is_accepted():
    data = {"run": {"duration_s": 3000, "output_interval_steps": 1000, "max_grain_steps": 1e13},
            "soil": {"n_grains": 4000}, "structure": {}}  # fmt: skip
    assert plan_from_dict(data).max_grain_steps == 1e13


def test_a_deposit_settled_with_more_friction_than_it_is_shaken_with_is_warned_of():
    from master.cosim.scene import plan_from_dict
    from tests.deposits import SMALL_SOIL

    poured = plan_from_dict({"soil": {**SMALL_SOIL, "settle_friction": 0.8}})  # settles at 0.8, shaken at 0.5
    assert any("compacts when the run starts" in w for w in poured.warnings)
    for soil in (
        {**SMALL_SOIL},
        {**SMALL_SOIL, "preset": "medium"},
        {**SMALL_SOIL, "preset": "loose"},  # the presets stand: settled with at most the shaking friction
        {**SMALL_SOIL, "settle_friction": 0.8, "friction": 0.8},
    ):
        assert not any("compacts" in w for w in plan_from_dict({"soil": soil}).warnings)


SHIPPED_SCENES = sorted((Path(__file__).resolve().parents[2] / "master" / "scenes").glob("*.toml"))


@pytest.mark.parametrize("path", SHIPPED_SCENES, ids=lambda p: p.stem)
def test_every_shipped_scene_and_its_study_validate(path):
    """A shipped scene that fails at its first run is a broken promise: each one (and each of its
    study members, soil and structure checked by their cores) must validate as it ships."""
    import tomllib

    from master.studies.members import parse_study

    data = tomllib.loads(path.read_text())
    plan = plan_from_dict(data, name=path.stem, base_dir=path.parent)
    assert plan.name == path.stem
    if "study" in data:
        assert len(parse_study(data, path.stem, path.parent).points) >= 1


def test_every_key_of_the_masters_tables_is_described_for_the_parameter_reference():
    # The docs' parameter reference is generated from SCHEMA and KEY_DOCS: a key added to one
    # without the other would be undocumented (or documented but refused).
    from master.cosim.scene import KEY_DOCS, SCHEMA

    described = {s: set(keys) for s, keys in KEY_DOCS.items()}
    declared = {s: set(keys) for s, keys in SCHEMA.items() if isinstance(keys, dict)}
    assert described == declared


FRAME_ONLY = {"run": {"duration_s": 1.0, "step_s": 1e-3}, "structure": {}}


@pytest.mark.parametrize(
    ("bedrock", "message"),
    [
        # a key the kind does not read was accepted and ignored
        ({"kind": "white_noise", "frequency_hz": 20.0},
         r"bedrock.frequency_hz is not allowed with kind = 'white_noise'"),
        ({"kind": "displacement", "band_low_hz": 5.0},
         r"bedrock.band_low_hz is not allowed with kind = 'displacement'"),
        # a band above Nyquist reached the structure as RMS 0.033 of the 0.5 asked, marked complete
        ({"kind": "white_noise", "band_high_hz": 1e5},
         r"band_high_hz = 100000 Hz is not allowed: expected at most the Nyquist"),
        ({"kind": "sweep", "band_high_hz": 600.0},
         r"band_high_hz = 600 Hz is not allowed: expected at most the Nyquist"),
        # a 1 s run inside a 10 s signal's 2 s start taper (RMS 0.27 of 0.5): 4 periods in the run
        (
            {"kind": "white_noise", "band_low_hz": 1.0, "signal_duration_s": 10.0},
            r"run.duration_s = 1 s is not allowed with bedrock.band_low_hz = 1 Hz: expected at least 4 "
            r"periods",
        ),
        # the FMU's Integer is 32-bit: 2^31 passed the scene and failed at FMU start
        ({"kind": "white_noise", "noise_seed": 2**31},
         r"noise_seed = 2147483648 is not allowed: expected <= 2147483647"),
    ],
)  # fmt: skip
def test_a_base_motion_the_run_would_not_deliver_is_refused(bedrock, message):
    with pytest.raises(SceneError, match=message):
        plan_from_dict({**FRAME_ONLY, "bedrock": bedrock})


def test_a_band_below_nyquist_and_a_run_of_four_periods_pass():
    plan_from_dict(
        {**FRAME_ONLY, "bedrock": {"kind": "white_noise", "band_low_hz": 4.0, "band_high_hz": 500.0}}
    )


@pytest.mark.parametrize(
    ("data", "message"),
    [
        # a step of 1e-300 s was refused naming run.duration_s, with a 300-digit step count
        (
            {"run": {"duration_s": 0.3, "step_s": 1e-300, "output_interval_steps": 1000000},
             "structure": {}},
            r"run.step_s = 1e-300 s is not allowed: the run's 0.3 s would take 3e\+299 communication steps",
        ),
        # a structure-only run had no bound at all (an ETA of 4.4 years was accepted)
        (
            {"run": {"duration_s": 1e6, "output_interval_steps": 1000},
             "structure": {"max_internal_step_s": 1e-6}},
            r"its structures need 4e\+12 degree-of-freedom steps .* run.max_grain_steps",
        ),
        # settle_friction was silently dropped beside a density target
        (
            {"run": {"duration_s": 0.01}, "soil": {"settle_friction": 0.2, "packing_fraction": 0.8}},
            r"settle_friction = 0.2 and packing_fraction = 0.8 are not allowed together",
        ),
        ({"run": {"duration_s": 0.01}, "soil": {"seed": 2**40}},
         r"soil.seed = 1099511627776 is not allowed: expected an integer in"),
    ],
)  # fmt: skip
def test_runs_and_inputs_that_cannot_be_what_was_asked_are_refused(data, message):
    with pytest.raises(SceneError, match=message):
        plan_from_dict(data)


def test_grid_values_that_are_one_structure_are_refused_and_zip_rows_once():
    from master.studies.members import parse_study

    base = {"run": {"duration_s": 0.01}, "structure": {}}
    grid = {"structure.storey_crack_depth_ratios": ["0.6", 0.6, "0.60"]}
    with pytest.raises(SceneError, match=r"lists '0.6' and 0.6: they are the same value"):
        parse_study({**base, "study": {"grid": grid}}, name="s")
    zipped = {
        "structure.storey_crack_depth_ratios": ["0.6", "0.3", 0.6],
        "bedrock.amplitude": [1e-4, 1e-4, 1e-4],
    }
    with pytest.raises(SceneError, match=r"study.zip rows 1 and 3 are the same point"):
        parse_study({**base, "study": {"zip": zipped}}, name="s")
    # a zip column may repeat a value: its rows differ
    zipped["bedrock.amplitude"] = [1e-4, 1e-4, 2e-4]
    assert len(parse_study({**base, "study": {"zip": zipped}}, name="s").members) == 3
