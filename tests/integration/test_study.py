"""`sandframe study` (issue 10): members over packing seeds and parameters, run on Dask.

Each test's study is small (a 240-grain deposit, 0.05 s) but runs the real thing: the FMUs
through fmpy inside Dask worker processes.
"""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from master.cosim.scene import SceneError
from master.studies.members import parse_study, read_series
from master.studies.study import run_study, study_dir
from sandframe_common.errors import ConfigError, SandframeWarning
from tests.deposits import soil_table

SCENE = (
    """
[run]
duration_s = 0.05
step_s = 1e-3

[bedrock]
kind = "displacement"
amplitude = 4e-4
frequency_hz = 20.0

"""
    + soil_table()
    + """
[structure]
structure_kind = "frame"
storey_crack_depth_ratios = "0.6"
"""
)
TWO_BY_TWO = SCENE + '\n[study]\nseeds = 2\ngrid = { "bedrock.amplitude" = [2e-4, 4e-4] }\n'
CLI = [sys.executable, "-c", "import sys; from master.cli import main; sys.exit(main())"]


def _study(tmp_path, text, name="tiny"):
    import tomllib

    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return parse_study(tomllib.loads(text), name=name, base_dir=tmp_path), path


def _outcomes(folder: Path) -> dict:
    """Member key -> (status, metrics, series): what must agree between two ways of running."""
    out = {}
    for f in sorted((folder / "members").glob("*.json")):
        rec = json.loads(f.read_text())
        out[rec["key"]] = (rec["status"], rec["metrics"], read_series(folder / "members", rec["key"]))
    return out


def _assert_same(a: dict, b: dict):
    assert a.keys() == b.keys() and a
    for key in a:
        (sa, ma, xa), (sb, mb, xb) = a[key], b[key]
        assert sa == sb == "ok" and ma == mb
        assert xa.keys() == xb.keys()
        for name in xa:
            np.testing.assert_array_equal(xa[name], xb[name], err_msg=f"{key} {name}")


def _table(path: Path, drop=("wall_s",)):
    rows = list(csv.DictReader(path.open()))
    return [{k: v for k, v in r.items() if k not in drop} for r in rows]


@pytest.fixture(scope="module")
def serial_reference(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("serial")
    study, _ = _study(tmp, TWO_BY_TWO)
    stats = run_study(study, study_dir(tmp, study.name), serial=True, progress=False)
    assert stats["complete"] and stats["members"]["ok"] == 4
    return study_dir(tmp, study.name)


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_local_cluster_gives_member_by_member_the_serial_results(serial_reference, tmp_path):
    study, _ = _study(tmp_path, TWO_BY_TWO)
    assert len(study.members) == 4 and len(study.jobs()) == 4  # 2 seeds x 2 amplitudes
    stats = run_study(study, study_dir(tmp_path, study.name), workers=2, progress=False)
    assert stats["complete"]
    _assert_same(_outcomes(serial_reference), _outcomes(study_dir(tmp_path, study.name)))
    pids = {
        json.loads(f.read_text())["worker_pid"]
        for f in (study_dir(tmp_path, "tiny") / "members").glob("*.json")
    }
    assert os.getpid() not in pids  # the members ran in the workers, not here


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_a_real_scheduler_and_two_worker_processes(serial_reference, tmp_path):
    """`dask scheduler` and `dask worker` started as a user would, on localhost."""
    from distributed import Client

    bindir = Path(sys.executable).parent
    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen([str(bindir / "dask"), "scheduler", "--scheduler-file", str(sched_file),
                               "--port", "0", "--no-dashboard", "--host", "127.0.0.1"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]  # fmt: skip
    try:
        for _ in range(300):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        worker = [str(bindir / "dask"), "worker", address, "--nworkers", "2", "--nthreads", "1"]
        worker.append("--no-dashboard")
        procs.append(subprocess.Popen(worker, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env))
        with Client(address, timeout=60) as c:
            c.wait_for_workers(2, timeout=120)
        study, _ = _study(tmp_path, TWO_BY_TWO)
        stats = run_study(study, study_dir(tmp_path, study.name), scheduler=address, progress=False)
        assert stats["complete"]
        _assert_same(_outcomes(serial_reference), _outcomes(study_dir(tmp_path, study.name)))
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=60)


def _ctrl_c_once_one_is_kept(cmd: list[str], kept) -> tuple[int, str]:
    """Run ``cmd`` as a terminal would and press Ctrl-C there (SIGINT to its whole process
    group) once ``kept()`` lists a finished result; returns (exit code, stderr). The driver
    starts with SIGINT's default action: a background job (nohup, a CI runner) starts its
    children with SIGINT ignored, which Python keeps, and a terminal does not."""
    default_ctrl_c = lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)  # noqa: E731
    driver = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              start_new_session=True, preexec_fn=default_ctrl_c)  # fmt: skip
    try:
        deadline = time.monotonic() + 300
        while not kept():
            assert driver.poll() is None, driver.communicate()
            assert time.monotonic() < deadline, "nothing finished in 300 s"
            time.sleep(0.05)
        os.killpg(driver.pid, signal.SIGINT)
        _, err = driver.communicate(timeout=120)
    finally:
        if driver.poll() is None:
            os.killpg(driver.pid, signal.SIGKILL)
    return driver.returncode, err


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_ctrl_c_of_a_study_keeps_its_members_and_prints_no_worker_traceback(tmp_path):
    """Ctrl-C as a terminal sends it, to the whole process group (the local cluster's workers
    too): exit 130, the finished members kept, one line from the driver and no traceback from
    a worker (each printed one before they started with SIGINT ignored)."""
    text = TWO_BY_TWO.replace("[2e-4, 4e-4]", "[2e-4, 4e-4, 3e-4]").replace("0.05", "0.3")
    scene = tmp_path / "tiny.toml"
    scene.write_text(text)
    folder = study_dir(tmp_path / "out", "tiny")
    cmd = [*CLI, "study", str(scene), "--out", str(tmp_path / "out"), "--workers", "2", "--no-plots"]
    members = lambda: list((folder / "members").glob("[!.]*.json"))  # noqa: E731
    code, err = _ctrl_c_once_one_is_kept(cmd, members)
    assert code == 130, err
    assert "study interrupted; the same command continues it" in err
    assert "Traceback" not in err, err
    done = len(members())
    assert 1 <= done < 6, "the study ended before Ctrl-C could stop it"


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_sigkill_of_the_driver_then_the_same_command_runs_only_the_rest(serial_reference, tmp_path):
    text = TWO_BY_TWO.replace("[2e-4, 4e-4]", "[2e-4, 4e-4, 3e-4]")  # 6 members, 6 soil runs
    scene = tmp_path / "tiny.toml"
    scene.write_text(text)
    folder = study_dir(tmp_path / "out", "tiny")
    cmd = [*CLI, "study", str(scene), "--out", str(tmp_path / "out"), "--workers", "1", "--no-plots"]
    driver = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while len(list((folder / "members").glob("*.json"))) < 1:
            assert driver.poll() is None, driver.communicate()
            assert time.monotonic() < deadline, "no member finished in 300 s"
            time.sleep(0.05)
        driver.send_signal(signal.SIGKILL)
        driver.wait(timeout=60)
    finally:
        if driver.poll() is None:
            driver.kill()
    done_before = len(list((folder / "members").glob("*.json")))
    assert 1 <= done_before < 6
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"{done_before} finished before, {6 - done_before} to run" in again.stderr
    # The final tables equal an uninterrupted study's: the serial reference covers 4 of the 6.
    ref = {r["key"]: r for r in _table(serial_reference / "members.csv")}
    got = {r["key"]: r for r in _table(folder / "members.csv")}
    assert set(ref) <= set(got) and all(r["status"] == "ok" for r in got.values())
    for key, row in ref.items():
        assert got[key] == row
    _assert_same(_outcomes(serial_reference), {k: v for k, v in _outcomes(folder).items() if k in ref})


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_a_study_suspended_longer_than_the_worker_ttl_loses_nothing(tmp_path):
    # Ctrl-Z and fg, a laptop asleep, SIGSTOP: a local cluster's scheduler took workers that sent
    # no heartbeat for Dask's worker-ttl (5 min) as hung and restarted them, and a study suspended
    # that long twice lost its running and queued members (a 16 000-grain study: 7 of 8). The TTL
    # is set to 2 s here to stand for the 5 min (Dask's floor is 10 heartbeats, 5 s); the study
    # is stopped twice for 12 s while members run.
    scene = tmp_path / "tiny.toml"
    scene.write_text(TWO_BY_TWO.replace("duration_s = 0.05", "duration_s = 0.5"))
    folder = study_dir(tmp_path / "out", "tiny")
    cmd = [*CLI, "study", str(scene), "--out", str(tmp_path / "out"), "--workers", "2", "--no-plots"]
    env = {**os.environ, "DASK_DISTRIBUTED__SCHEDULER__WORKER_TTL": "2s"}
    driver = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                              start_new_session=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 300
        while not list((folder / "members").glob("*.json")):  # members are running
            assert driver.poll() is None, driver.communicate()
            assert time.monotonic() < deadline, "no member finished in 300 s"
            time.sleep(0.05)
        for _ in range(2):
            os.killpg(driver.pid, signal.SIGSTOP)
            time.sleep(12.0)
            os.killpg(driver.pid, signal.SIGCONT)
            time.sleep(2.0)
        out, err = driver.communicate(timeout=600)
    finally:
        if driver.poll() is None:
            os.killpg(driver.pid, signal.SIGKILL)
    assert driver.returncode == 0, err
    rows = _table(folder / "members.csv")
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows), err


def test_a_failing_member_is_recorded_and_the_others_finish(tmp_path):
    # dt_s = 1e-3 s is far above this deposit's stability limit: the soil FMU refuses it at
    # initialisation, after the deposit is known - a runtime failure, not a scene error.
    text = SCENE + '\n[study]\nzip = { "soil.dt_s" = [0.0, 1e-3] }\n'
    study, _ = _study(tmp_path, text)
    out = study_dir(tmp_path, study.name)
    stats = run_study(study, out, workers=2, progress=False)
    assert stats["members"] == {"ok": 1, "failed": 1, "lost": 0, "interrupted": 0, "pending": 0}
    assert not stats["complete"]
    rows = {r["soil.dt_s"]: r for r in _table(out / "members.csv")}
    assert rows["0.0"]["status"] == "ok"
    assert rows["0.001"]["status"] == "failed" and "stability limit" in rows["0.001"]["message"]
    # A rerun keeps the recorded failure (it would fail again) unless asked to retry it.
    again = run_study(study, out, workers=1, progress=False)
    assert again["members"]["failed"] == 1


def test_structures_sharing_a_soil_member_share_its_soil_run(tmp_path):
    text = SCENE + '\n[study]\nseeds = 2\ngrid = { "structure.storey_crack_depth_ratios" = ["0", "0.6"] }\n'
    study, _ = _study(tmp_path, text)
    jobs = study.jobs()
    assert len(study.members) == 4 and len(jobs) == 2  # one soil run per seed, two frames each
    assert all(len(j["variants"]) == 2 for j in jobs.values())
    out = study_dir(tmp_path, study.name)
    run_study(study, out, serial=True, progress=False)
    got = _outcomes(out)
    by_seed = {}
    for m in study.members:
        by_seed.setdefault(m.seed, []).append(got[m.key][2])
    for a, b in by_seed.values():  # same soil signal, different frames
        np.testing.assert_array_equal(a["surface_acceleration"], b["surface_acceleration"])
        assert not np.array_equal(a["node4.displacement"], b["node4.displacement"])
    # paired.csv: each seed's a/h 0.6 member against the same seed's a/h 0 member (issue 17),
    # checked against differences worked out here from members.csv. The soil metrics come from
    # one soil run per seed: their paired difference is exactly 0.
    rows = _table(out / "members.csv")
    axis = "structure.storey_crack_depth_ratios"
    by = {(r[axis], r["seed"]): r for r in rows}
    paired = {r["metric"]: r for r in _table(out / "paired.csv")}
    top = "top_peak_displacement_m"
    d = [float(by[("0.6", s)][top]) - float(by[("0", s)][top]) for s in ("1", "2")]
    mean, half = (d[0] + d[1]) / 2, 12.706204736174698 * abs(d[0] - d[1]) / 2  # t(0.975, 1)
    assert float(paired[top]["mean_difference"]) == pytest.approx(mean, rel=1e-9)
    assert float(paired[top]["ci95_low"]) == pytest.approx(mean - half, rel=1e-9)
    assert paired[top]["resolved"] == str(abs(mean) > half)
    assert float(paired["surface_peak_acceleration_m_s2"]["mean_difference"]) == 0.0
    assert paired["surface_peak_acceleration_m_s2"]["resolved"] == "False"
    stats = json.loads((out / "stats.json").read_text())
    assert {p["point"]["structure.storey_crack_depth_ratios"] for p in stats["points"]} == {"0", "0.6"}
    assert all(p["metrics"]["top_peak_displacement_m"]["n"] == 2 for p in stats["points"])
    assert (out / "surface-ensemble.png").stat().st_size > 0


@pytest.mark.parametrize(
    ("study_text", "message"),
    [
        ("seeds = 0", "study.seeds = 0 is not allowed"),
        ('grid = { "soil.frcition" = [0.1] }', "did you mean 'soil.friction'"),
        ('grid = { "soil.seed" = [1, 2] }', "use study.seeds"),
        ('grid = { "ground.amplitude" = [1] }', "section one of soil, bedrock, bedrock_x, structure, run"),
        ('zip = { "soil.friction" = [0.1, 0.2], "soil.restitution" = [0.5] }', "equally long"),
        ('grid = { "soil.friction" = [-1.0] }', "friction"),
        ('grid = { "soil.friction" = [] }', "non-empty list"),
        ("sedes = 3", "study.sedes is not a known key"),
        # 1e7 points: refused by its size before it is built (it took 3.7 GB, then MemoryError)
        (
            'grid = { "soil.friction" = ['
            + ", ".join(f"{0.5 + k * 1e-4:.4f}" for k in range(1000))
            + '], "bedrock.amplitude" = ['
            + ", ".join(f"{(k + 1) * 1e-8:.8g}" for k in range(10000))
            + "] }",
            r"10000000 points x 1 seeds = 10000000 members: more than 100000",
        ),
    ],
)
def test_bad_studies_are_refused_before_anything_runs(tmp_path, study_text, message):
    with pytest.raises(SceneError, match=message.replace("(", r"\(").replace(")", r"\)")):
        _study(tmp_path, SCENE + "\n[study]\n" + study_text + "\n")


def test_a_structure_only_study_has_no_seeds(tmp_path):
    text = SCENE.split("[soil]")[0] + '[structure]\nstructure_kind = "frame"\n\n[study]\nseeds = 3\n'
    with pytest.raises(SceneError, match="without \\[soil\\]"):
        _study(tmp_path, text)


def test_a_second_driver_on_the_same_study_folder_is_refused(tmp_path):
    from master.studies.study import StudyBusyError, StudyLock

    folder = tmp_path / "s"
    folder.mkdir()
    with (
        StudyLock(folder),
        pytest.raises(StudyBusyError, match="another `sandframe study`"),
        StudyLock(folder),
    ):
        pass


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_reproduce_over_seeds_agrees_with_the_single_run_for_seed_one(tmp_path):
    """`sandframe reproduce --seeds 2`: seed 1 of each preset is the plain reproduce's run (the
    same packing, a deterministic run), and each row's mean and CI are those of its values."""
    from master.studies.reproduce import reproduce, reproduce_seeds

    single = reproduce(tmp_path / "one", quick=True, progress=False, duration_s=0.1)
    seeded = reproduce_seeds(tmp_path / "two", 2, quick=True, duration_s=0.1, progress=False, workers=2)
    rows = {r["trend"]: r for r in seeded["rows"]}
    for preset in ("dense", "medium", "loose"):
        r = rows[f"motion amplifies bedrock -> surface, peak acc. ratio, {preset}"]
        assert r["values"][0] == single["amplification_peak_surface_over_bedrock"][preset]
        assert r["n"] == 2 and r["values"][0] != r["values"][1]  # two packings, two answers
    r = rows["dense vs loose, damaged frame peak disp. [%]"]
    assert r["values"][0] == pytest.approx(single["dense_vs_loose_pct"], rel=1e-12)
    # Each row's interval worked out here from its two values: mean +- t(0.975, 1) |x1 - x2| / 2,
    # t(0.975, 1) = 12.7062047 (tables); resolved when the reference lies outside it.
    for r in seeded["rows"]:
        x1, x2 = r["values"]
        mean, half = (x1 + x2) / 2, 12.706204736174698 * abs(x1 - x2) / 2
        assert r["mean"] == pytest.approx(mean, rel=1e-12)
        assert (r["ci_low"], r["ci_high"]) == pytest.approx((mean - half, mean + half), rel=1e-9, abs=1e-15)
        assert r["resolved"] == (abs(mean - r["reference"]) > half)
    table = (tmp_path / "two" / "reproduce-seeds.md").read_text()
    assert "mean +- 95 % CI over 2 seeds" in table and "sign resolved" in table
    # every row again over the steady window: seed 1's is the single run's steady value
    r = rows["dense vs loose, damaged frame peak disp. [%] [steady, from 0.05 s]"]
    assert r["values"][0] == pytest.approx(single["steady"]["dense_vs_loose_pct"], rel=1e-12)
    assert len(seeded["rows"]) == 2 * len({t.split(" [steady")[0] for t in rows})
    # the presets' measured density over the seeds; seed 1's is the single run's packing
    for preset in ("dense", "medium", "loose"):
        d = seeded["preset_density"][preset]["packing_fraction"]
        assert d["n"] == 2 and d["values"][0] == single["preset_density"][preset]["packing_fraction"]["mean"]
    assert "measured bulk state (mean +- 95 % CI over 2 seeds)" in table


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_reproduce_over_seeds_keeps_its_runs_and_grows_by_the_seeds_it_lacks(tmp_path, capsys):
    """Each finished run of `reproduce --seeds` is kept in OUT/runs as it comes: the same
    command again runs nothing and gives the same table; --seeds 3 after --seeds 2 runs only
    seed 3 (one run per preset); a kept file cut short is warned of and run again."""
    from master.studies.reproduce import reproduce_seeds
    from master.studies.study import StudyBusyError, StudyLock

    out = tmp_path / "seeded"
    two = reproduce_seeds(out, 2, quick=True, duration_s=0.05, workers=2)
    assert "7 runs, 0 kept from before" in capsys.readouterr().err
    with StudyLock(out), pytest.raises(StudyBusyError, match="another `sandframe reproduce` is writing"):
        reproduce_seeds(out, 2, quick=True, duration_s=0.05, serial=True)  # a second run at once
    kept = sorted((out / "runs").glob("*.npz"))
    assert len(kept) == 7  # the bedrock run and 3 presets x 2 seeds
    again = reproduce_seeds(out, 2, quick=True, duration_s=0.05, serial=True)
    assert "7 runs, 7 kept from before" in capsys.readouterr().err
    assert [r["values"] for r in again["rows"]] == [r["values"] for r in two["rows"]]
    assert again["preset_density"] == two["preset_density"]
    cut = next(f for f in kept if f.name.startswith("loose-seed2"))
    cut.write_bytes(cut.read_bytes()[:100])  # as a full disk or a kill mid-write would leave it
    with pytest.warns(SandframeWarning, match="loose-seed2.*cannot be read back"):
        three = reproduce_seeds(out, 3, quick=True, duration_s=0.05, serial=True)
    assert "10 runs, 6 kept from before in" in capsys.readouterr().err  # 3 new seeds + the cut one
    for r2, r3 in zip(two["rows"], three["rows"], strict=True):
        assert r3["values"][:2] == pytest.approx(r2["values"], rel=1e-12)  # the rerun: the same run
        assert r3["n"] == 3


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_ctrl_c_of_reproduce_over_seeds_keeps_the_finished_runs(tmp_path):
    """Ctrl-C (SIGINT to the process group, as a terminal sends it) once a run has finished:
    exit 130 naming how many runs are kept, and the same command goes on from them."""
    out = tmp_path / "seeded"
    cmd = [
        *CLI,
        "reproduce",
        "--quick",
        "--seeds",
        "2",
        "--duration",
        "0.2",
        "--workers",
        "2",
        "--out",
        str(out),
    ]
    runs = lambda: list((out / "runs").glob("[!.]*.npz"))  # noqa: E731 - kept, not being written
    code, err = _ctrl_c_once_one_is_kept(cmd, runs)
    kept = len(runs())
    assert code == 130, err
    assert f"interrupted; {kept} of 7 runs kept in" in err and "Traceback" not in err
    assert 1 <= kept < 7, "the runs ended before Ctrl-C could stop them"
    assert not (out / "reproduce-seeds.json").exists()  # no table from part of the runs
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"7 runs, {kept} kept from before" in again.stderr
    assert json.loads((out / "reproduce-seeds.json").read_text())["seeds"] == 2


ACCURACY_SCENE = (
    """
[run]
duration_s = 0.02
step_s = 1e-3
[bedrock]
kind = "displacement"
amplitude = 4e-4
frequency_hz = 20.0
"""
    + soil_table(n_grains=120)
    + """"""
)


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_accuracy_over_seeds_sets_each_error_against_the_sampling_spread(tmp_path):
    from master.cosim.scene import load
    from master.studies.accuracy import seeds_study, study, write_seeds

    scene = tmp_path / "acc.toml"
    scene.write_text(ACCURACY_SCENE)
    plan = load(scene)
    result = seeds_study(plan, 2, progress=lambda m: None, workers=2)
    # Seed 1 on the workers is the single study's deposit and runs: the same quantities.
    single = study(load(scene), progress=lambda m: None)
    for a, b in zip(single["table"], result["per_seed"][1]["table"], strict=True):
        assert (a["knob"], a["value"]) == (b["knob"], b["value"]) and a["q"] == b["q"]
    knobs = {r["knob"] for r in result["rows"]}
    assert {"comm_step_s", "dem_dt_fraction", "n_grains", "joint"} <= knobs
    # Each row against numbers worked out here from the two seeds' raw quantities: the 95 %
    # Student-t half-width of two values is t(0.975, 1) |x1 - x2| / 2 with t(0.975, 1) =
    # 12.7062047 (tables), and the finest level of a ladder is its own reference (error 0).
    t975_1 = 12.706204736174698
    for r in result["rows"]:
        runs = [[x for x in result["per_seed"][s]["table"] if x["knob"] == r["knob"]] for s in (1, 2)]
        level = [x["value"] for x in runs[0]].index(r["value"])
        finest = [rs[-1]["q"][r["quantity"]] for rs in runs]
        here = [rs[level]["q"][r["quantity"]] for rs in runs]
        ref = (finest[0] + finest[1]) / 2
        assert r["ensemble_error"] == pytest.approx(abs((here[0] + here[1]) / 2 - ref) / abs(ref), rel=1e-9)
        half = t975_1 * abs(finest[0] - finest[1]) / 2 / abs(ref)
        assert r["sampling_ci_rel"] == pytest.approx(half, rel=1e-9)
        if level == len(runs[0]) - 1:
            assert r["ensemble_error"] == 0.0 and r["verdict"] == "within sampling noise"
        elif r["knob"] != "n_grains":  # paired by seed: the CI of the per-seed differences
            d = [here[0] - finest[0], here[1] - finest[1]]
            mean_d, half_d = (d[0] + d[1]) / 2, t975_1 * abs(d[0] - d[1]) / 2
            assert r["paired_difference"]["mean"] == pytest.approx(mean_d, rel=1e-9, abs=1e-300)
            assert (r["verdict"] == "within sampling noise") == (not abs(mean_d) > half_d)
        assert len(r["single_sample_errors"]) == 2
    md = (write_seeds(result, tmp_path / "out") / "accuracy-seeds.md").read_text()
    assert "quantities within sampling noise" in md and "| comm_step_s |" in md


@pytest.mark.slow  # a long process test: .ci/run runs it (pytest -m slow)
def test_a_worker_killed_mid_member_costs_a_retry_not_the_study(tmp_path):
    """SIGKILL of the local cluster's worker process while it runs: the nanny starts a new
    one, the member runs again there (allowed-failures = 1) and the study completes. (Before:
    the FMUs were scattered data held by that worker alone, and every member was cancelled.)"""
    import psutil

    text = SCENE.replace("duration_s = 0.05", "duration_s = 4.0")  # a member outlasts the kill
    text += '\n[study]\ngrid = { "bedrock.amplitude" = [1.5e-4, 2.5e-4] }\n'
    scene = tmp_path / "tiny.toml"
    scene.write_text(text)
    cmd = [
        *CLI,
        "study",
        str(scene),
        "--out",
        str(tmp_path / "out"),
        "--workers",
        "1",
        "--no-plots",
        "--quiet",
    ]
    driver = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    victim = None
    deadline = time.monotonic() + 120
    while victim is None and time.monotonic() < deadline:
        kids = [p for p in psutil.Process(driver.pid).children() if "spawn_main" in " ".join(p.cmdline())]
        victim = kids[0] if kids else None
        time.sleep(0.2)
    assert victim is not None, "no worker process appeared"
    time.sleep(3.0)  # let it take a member
    t_kill = time.time()
    victim.kill()
    out, err = driver.communicate(timeout=600)
    assert driver.returncode == 0, err
    recs = [json.loads(f.read_text()) for f in (tmp_path / "out" / "tiny-study" / "members").glob("*.json")]
    assert len(recs) == 2 and all(r["status"] == "ok" for r in recs)
    # The killed worker may have finished a member before it was killed (kernels get faster:
    # a 2 s member once outlasted the 3 s wait and later did not), never one after; the member
    # it was running ran again on the new worker.
    by_victim = [r for r in recs if r["worker_pid"] == victim.pid]
    assert all(r["timing_unix_s"]["ended"] < t_kill for r in by_victim)
    retried = [r for r in recs if r["worker_pid"] != victim.pid]
    assert retried and all(r["timing_unix_s"]["started"] > t_kill for r in retried)


def test_a_study_with_probes_reports_the_depth_profile_over_seeds(tmp_path):
    """Each member's probe metrics are its own series' depth profile; stats.csv carries their
    mean and CI over the seeds like any other metric."""
    from master.analysis.site import depth_profile

    soil = SCENE.replace("n_layers = 2", "n_layers = 4").replace("= 0.3\n", "= 0.3\nrecord_probes = true\n")
    text = soil + "[study]\nseeds = 2\n"
    study, _ = _study(tmp_path, text, name="probes")
    folder = study_dir(tmp_path, study.name)
    assert run_study(study, folder, serial=True, progress=False)["complete"]
    for f in (folder / "members").glob("*.json"):
        rec = json.loads(f.read_text())
        series = read_series(folder / "members", rec["key"])
        assert len(rec["info"]["probe_heights_m"]) == 3
        prof = depth_profile(series["time_s"], series, rec["info"])
        for k in (1, 2, 3):
            assert (
                rec["metrics"][f"probe{k}_peak_acceleration_m_s2"]
                == prof["points"][k]["peak_acceleration_m_s2"]
            )
        assert [rec["metrics"][f"layer{k}_peak_strain"] for k in (1, 2, 3, 4)] == [
            L["peak_strain"] for L in prof["layers"]
        ]
    with open(folder / "stats.csv") as fh:
        rows = {r["metric"]: r for r in csv.DictReader(fh)}
    assert rows["layer1_peak_strain"]["n"] == "2" and float(rows["layer1_peak_strain"]["mean"]) > 0


def test_a_truncated_member_file_is_run_again_not_kept_as_ok(tmp_path):
    # A member whose .npz was cut stayed 'ok' and then every plot of the study crashed.
    study, _ = _study(tmp_path, SCENE + "[study]\nseeds = 2\n", name="cut")
    out = study_dir(tmp_path, study.name)
    assert run_study(study, out, serial=True, progress=False, plots=False)["complete"]
    first = out / "members" / f"{study.members[0].key}.npz"
    first.write_bytes(first.read_bytes()[: first.stat().st_size // 2])
    with pytest.warns(SandframeWarning, match=rf"member file .*{study.members[0].key}.json is damaged .*npz"):
        again = run_study(study, out, serial=True, progress=False)
    assert again["complete"] and again["members"]["ok"] == 2
    assert read_series(out / "members", study.members[0].key) is not None  # written whole again
    assert (out / "surface-ensemble.png").is_file()


def test_a_member_key_follows_the_content_of_its_record_file(tmp_path):
    # Keys hashed the record's path: after an edit in place the old members stayed 'current'.
    rec = tmp_path / "rec.csv"
    rec.write_text("".join(f"{k * 1e-3}, {k % 7 - 3}\n" for k in range(200)))
    text = (
        SCENE.replace('kind = "displacement"', 'kind = "record"\nrecord_file = "rec.csv"')
        .replace("amplitude = 4e-4\n", "")  # a record reads no amplitude or frequency: refused
        .replace("frequency_hz = 20.0\n", "")
        + "[study]\nseeds = 1\n"
    )
    before, _ = _study(tmp_path, text, name="rec")
    rec.write_text("".join(f"{k * 1e-3}, {k % 5 - 2}\n" for k in range(200)))
    after, _ = _study(tmp_path, text, name="rec")
    assert before.members[0].key != after.members[0].key
    again, _ = _study(tmp_path, text, name="rec")
    assert again.members[0].key == after.members[0].key  # and only the content moves it


def test_a_scheduler_address_that_is_no_address_is_refused_at_once():
    from master.studies.executor import check_scheduler_address

    with pytest.raises(ConfigError, match=r"--scheduler = 'garbage' is not allowed: expected a Dask"):
        check_scheduler_address("garbage")
    assert check_scheduler_address("tcp://10.0.0.1:8786") == "tcp://10.0.0.1:8786"


@pytest.mark.slow  # each waits for its timeout (15-20 s)
@pytest.mark.parametrize("server", ["nothing", "http"])
def test_a_scheduler_that_does_not_answer_dask_is_refused_within_its_timeout(server, tmp_path):
    # Nothing listening, or a web server: it hung for 60 s and ended in a traceback, or asked
    # to allocate 3 EiB. Only loopback addresses, started and stopped here.
    import socket
    import threading
    from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

    from master.studies.executor import connect
    from sandframe_common.errors import SetupError

    httpd = None
    if server == "http":
        httpd = ThreadingHTTPServer(("127.0.0.1", 0), BaseHTTPRequestHandler)
        httpd.daemon_threads = True  # a handler stuck on the client's socket does not block shutdown
        threading.Thread(target=httpd.serve_forever, daemon=True).start()
        port = httpd.server_address[1]
    else:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]  # free, and closed again: nothing listens
    t0 = time.perf_counter()
    try:
        with pytest.raises(
            SetupError, match=rf"--scheduler tcp://127.0.0.1:{port}: no Dask scheduler answered"
        ):
            connect(f"tcp://127.0.0.1:{port}")
    finally:
        if httpd is not None:
            httpd.shutdown()
    assert time.perf_counter() - t0 < 30


def test_the_stats_name_the_code_the_members_ran_not_the_code_on_disk_at_the_end(tmp_path, monkeypatch):
    # stats.json's code_version was computed when the tables were written: an edit of the code
    # during a study relabelled every finished member's numbers with the edited code.
    import master.studies.study as study_mod

    text = (
        SCENE.split("[soil]")[0]
        + '[structure]\nstructure_kind = "frame"\n\n[study]\ngrid = { "bedrock.amplitude" = [2e-4, 4e-4] }\n'
    )
    study, _ = _study(tmp_path, text)
    parsed = study.code_version
    assert parsed
    monkeypatch.setattr(study_mod, "code_version", lambda: "edited-since")
    stats = run_study(study, study_dir(tmp_path, study.name), serial=True, progress=False)
    assert stats["complete"]
    assert stats["code_version"] == parsed
    written = json.loads((study_dir(tmp_path, study.name) / "stats.json").read_text())
    assert written["code_version"] == parsed


def test_a_zip_study_keeps_its_scenes_name():
    """The study's folder is named after its scene (the zip's axes once named it after the last
    of them: 'soil.settle_friction-study')."""
    from master.studies.members import parse_study
    from tests.deposits import SMALL_SOIL

    data = {"soil": dict(SMALL_SOIL), "study": {"zip": {"soil.preset": ["dense", "loose"],
                                                        "soil.friction": [0.5, 0.3]}}}  # fmt: skip
    assert parse_study(data, name="presets").name == "presets"
