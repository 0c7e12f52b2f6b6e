"""The review's defects that need no FMU: each test failed before its fix."""

import json
import math
import warnings

import numpy as np
import pytest

from master.cli import build_parser
from master.cosim.scene import SceneError, plan_from_dict
from master.output.rundir import summary
from sandframe_common.errors import ConfigError
from sandframe_common.records import read_record

SMALL_SOIL = {"width_m": 0.25, "n_layers": 2, "n_grains": 240, "deposit_height_m": 0.3}


# -- A2: build-fmus with no FMU named -------------------------------------------------------------
def test_build_fmus_parses_without_names():
    # argparse 3.11 refused nargs="*" with choices and an empty list ("invalid choice: []").
    args = build_parser().parse_args(["build-fmus"])
    assert args.which == []


# -- A4: a damaged deposit cache is settled again -------------------------------------------------
@pytest.mark.parametrize("damage", ["truncate", "empty", "garbage"])
def test_damaged_cache_entry_is_replaced(damage, tmp_path, monkeypatch):
    from soil_fmu.config import Deposit, default_layers
    from soil_fmu.packing import cache_dir, deposit_key, load_or_settle

    monkeypatch.setenv("SANDFRAME_CACHE", str(tmp_path))
    dep = Deposit(width_m=0.25, layers=default_layers(n_layers=2, n_grains=120, height_m=0.2, width_m=0.25))
    good, cached = load_or_settle(dep)
    assert not cached
    path = cache_dir() / f"deposit-{deposit_key(dep)}.npz"
    blob = path.read_bytes()
    path.write_bytes({"truncate": blob[: len(blob) // 2], "empty": b"", "garbage": b"not a zip"}[damage])
    with pytest.warns(UserWarning, match=rf"deposit cache entry {path}.* cannot be used"):
        state, cached = load_or_settle(dep)
    assert not cached  # settled again...
    np.testing.assert_array_equal(state["pos"], good["pos"])  # ... to the same deposit (same seed)
    again, cached = load_or_settle(dep)  # and the entry written anew is used
    assert cached
    np.testing.assert_array_equal(again["pos"], good["pos"])


# -- A5: bounded inputs, never "complete" with a NaN ----------------------------------------------
def test_absurd_bedrock_amplitude_is_refused_before_running():
    with pytest.raises(SceneError, match=r"bedrock.amplitude = 1e\+300 .* at most 10000 m/s2"):
        plan_from_dict({"bedrock": {"amplitude": 1e300}, "structure": {}})


def test_summary_of_a_result_with_nan_is_incomplete_and_valid_json():
    from master.cosim.loop import Result

    plan = plan_from_dict({"run": {"duration_s": 0.003}, "structure": {}})
    t = np.array([0.0, 0.001, 0.002, 0.003])
    res = Result(plan, t, {"node4.displacement": np.array([0.0, 1.0, np.nan, 2.0])})
    info = summary(res)
    assert info["complete"] is False and "node4.displacement" in info["message"]
    assert info["peak"]["node4.displacement"] is None
    json.loads(json.dumps(info, allow_nan=False))  # strict JSON: no NaN token


def test_soil_refuses_non_finite_input_and_keeps_its_state():
    from soil_fmu.config import SoilConfig
    from soil_fmu.model import SoilModel

    model = SoilModel(SoilConfig.from_parameters({**SMALL_SOIL, "excitation_kind": "input"}))
    model.advance(0.0, 1e-3, 1.0)
    before = model.system.pos.copy()
    with pytest.raises(ConfigError, match=r"bedrock_acceleration_input = 1e\+308 at t = 0.001 s"):
        model.advance(1e-3, 1e-3, 1e308)
    np.testing.assert_array_equal(model.system.pos, before)


# -- A6: inputs that crashed deep inside --------------------------------------------------------
def test_zero_gravity_is_refused_with_its_range():
    from soil_fmu.config import SoilConfig

    with pytest.raises(ConfigError, match=r"^gravity_m_s2 = 0.0 is not allowed: .*\(0, 100\] m/s2"):
        SoilConfig.from_parameters({**SMALL_SOIL, "gravity_m_s2": 0.0})


def test_extreme_section_is_refused_not_an_eigenvalue_failure():
    from frame_fmu.config import StructureConfig

    with pytest.raises(ConfigError, match=r"^section_depth_m = 1e\+200 .* \(0, 100\] m"):
        StructureConfig.from_parameters({"section_depth_m": 1e200})


# -- A7 rollback: a refused step leaves the deposit exactly where it was ----------------------------
def test_refused_soil_step_is_undone_and_can_be_retried():
    from soil_fmu.config import SoilConfig
    from soil_fmu.model import SoilModel

    cfg = SoilConfig.from_parameters({**SMALL_SOIL, "excitation_kind": "input"})
    ref, retried = SoilModel(cfg), SoilModel(cfg)
    for k in range(5):
        ref.advance(k * 1e-3, 1e-3, 2.0)
        if k == 3:
            with pytest.raises(ConfigError):
                retried.advance(k * 1e-3, 1e-3, math.inf)
        retried.advance(k * 1e-3, 1e-3, 2.0)
    # The same deterministic arithmetic from a restored state: bit-identical.
    np.testing.assert_array_equal(retried.system.pos, ref.system.pos)
    assert retried.surface_acceleration == ref.surface_acceleration


# -- A8: unbounded work -----------------------------------------------------------------------------
def test_ten_million_grains_are_refused_at_once():
    from soil_fmu.config import SoilConfig

    with pytest.raises(ConfigError, match=r"n_grains = 10000000 .* max_grains = 200000"):
        SoilConfig.from_parameters({"n_grains": 10_000_000})


def test_tiny_internal_step_is_refused_before_running():
    with pytest.raises(SceneError, match=r"max_internal_step_s = 1e-12 .* 0 .* or a step in \[1e-07, 10\] s"):
        plan_from_dict({"structure": {"max_internal_step_s": 1e-12}})
    with pytest.raises(SceneError, match=r"asks for 1000000 Newmark steps per step; expected at most 100000"):
        plan_from_dict({"run": {"step_s": 0.1}, "structure": {"max_internal_step_s": 1e-7}})


# -- A9: one record reader, with line numbers -------------------------------------------------------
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


def test_structure_only_scene_reads_records_with_the_same_reader(tmp_path):
    (tmp_path / "bad.csv").write_text("0 1\n0 2\n")
    with pytest.raises(SceneError, match=r"bedrock.record_file = .* line 2: time 0.0 s repeats"):
        plan_from_dict(
            {"bedrock": {"kind": "record", "record_file": "bad.csv"}, "structure": {}}, base_dir=tmp_path
        )


# -- A11: the run's own numbers -------------------------------------------------------------------
def test_duration_that_is_not_a_whole_number_of_steps_is_refused():
    with pytest.raises(SceneError, match=r"run.duration_s = 0.0105 .* whole number of run.step_s = 0.001"):
        plan_from_dict({"run": {"duration_s": 0.0105}, "structure": {}})


def test_output_interval_longer_than_the_run_is_refused():
    with pytest.raises(SceneError, match=r"output_interval_steps = 50 .* <= the run's 10 steps"):
        plan_from_dict({"run": {"duration_s": 0.01, "output_interval_steps": 50}, "structure": {}})


def test_input_above_nyquist_warns():
    plan = plan_from_dict({"bedrock": {"frequency_hz": 1e4, "amplitude": 1e-9}, "structure": {}})
    assert any("Nyquist frequency 1/(2 h) = 500 Hz" in w for w in plan.warnings)
    assert plan_from_dict({"structure": {}}).warnings == ()


# -- B: one source of truth -------------------------------------------------------------------------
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


# -- A3: the automatic thread count never falls into libgomp's spin-wait collapse ------------------
def test_automatic_threads_is_one_for_any_deposit_size():
    # benchmarks/bench_threads.py: two threads lost 3-6x beside one busy process (spinning) or
    # 2x on an idle machine (sleeping); automatic therefore never threads.
    from soil_fmu.model import auto_threads

    assert {auto_threads(n) for n in (100, 4000, 200_000)} == {1}


# -- A11: a step's statistics cover the whole step, also after a neighbour-buffer overflow -------
def test_step_statistics_survive_a_neighbour_buffer_overflow():
    from soil_fmu.config import SoilConfig
    from soil_fmu.model import SoilModel

    cfg = SoilConfig.from_parameters({**SMALL_SOIL, "amplitude": 2e-3, "frequency_hz": 10.0})
    plain, tight = SoilModel(cfg), SoilModel(cfg)
    s = tight.system
    # The kernel may use only the list entries it has now: the next rebuild that needs more
    # overflows, the Python layer grows the buffers and the kernel resumes mid-step.
    s.capacity = int(s.live()[0][-1])
    for k in range(40):
        plain.advance(k * 1e-3, 1e-3)
        cap = s.capacity
        tight.advance(k * 1e-3, 1e-3)
        # Same trajectory (the overflow undoes its drift; velocities then differ at 1e-15,
        # which the granular chaos amplifies later), so the same statistics for this step.
        assert tight.base_force == pytest.approx(plain.base_force, rel=1e-9)
        assert tight.max_overlap_ratio == pytest.approx(plain.max_overlap_ratio, rel=1e-9)
        if s.capacity > cap:
            break  # the overflow step was checked: it covered all of its sub-steps
    else:
        pytest.fail("no neighbour-buffer overflow happened")
