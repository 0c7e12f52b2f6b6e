"""Automatic threads (soil_fmu.threads): the force pass gives the same bits on one thread or two,
a switch mid-run keeps the run's state and energy balance, and the chooser follows the timings."""

import math
import subprocess
import time

import numpy as np
import pytest

from soil_fmu import kernels as K
from soil_fmu import threads as T
from soil_fmu.config import Numerics
from soil_fmu.model import SoilModel
from soil_fmu.threads import BUDGET, CHUNKED_MIN_GRAINS, SURGE, TRIAL_FIRST, WIN, ThreadChooser
from tests.deposits import small_config
from tests.unit.dem_helpers import system


def run(threads, switch_every=0, steps=40, calls=6):
    """A small deposit shaken for ``calls`` kernel calls; ``switch_every`` > 0 flips the pass
    between this thread and the threads every that many calls (as the chooser may)."""
    m = SoilModel(small_config())
    s = m.system
    s.set_threads(threads, chunks=2)  # the pass of a deposit of CHUNKED_MIN_GRAINS or more
    s.chooser = None
    for c in range(calls):
        if switch_every:
            s._threaded[0] = (c // switch_every) % 2
        s.run(steps, m.time_s + c * steps * m.dt_s, m.dt_s, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4,
              2 * np.pi * 20.0)  # fmt: skip
    return s


def test_one_thread_two_threads_and_switching_give_the_same_bits():
    one, two, mixed = run(1), run(2), run(0, switch_every=1)
    assert one.chunks == two.chunks == mixed.chunks == 2
    assert one._threaded[0] == 0 and two._threaded[0] == 1
    for a in ("pos", "vel", "omega", "force", "torque", "wall_hist"):
        np.testing.assert_array_equal(getattr(one, a), getattr(two, a), err_msg=a)
        np.testing.assert_array_equal(getattr(one, a), getattr(mixed, a), err_msg=a)
    assert np.isfinite(mixed.pos).all() and mixed.kinetic_energy() > 0.0


def test_three_chunks_give_the_same_bits_on_one_thread_or_three():
    """A chunk's rows that an earlier chunk reaches into are finished after the chunks, the rest
    in the pass (threads) or after it (one thread): with three chunks a middle chunk's rows may
    be reached by the first chunk or not at all, and each way must sum as the other."""
    ends = []
    for threads in (1, 3):
        m = SoilModel(small_config())
        s = m.system
        s.set_threads(threads, chunks=3)
        s.chooser = None
        s.run(120, 0.0, m.dt_s, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, 2 * np.pi * 20.0)
        ends.append(s)
    assert ends[1]._threaded[0] == 1 and ends[0]._threaded[0] == 0
    for a in ("pos", "vel", "omega", "force", "torque", "wall_hist"):
        np.testing.assert_array_equal(getattr(ends[0], a), getattr(ends[1], a), err_msg=a)


def test_settling_steps_with_damping_and_fire_give_the_same_bits_on_one_thread_or_two():
    """The threaded pass damps each row (settling's local damping) and makes the next step's
    kick and drift in its own parallel region; FIRE's pass only sums: both as one thread does."""
    ends = []
    for threads in (1, 2):
        m = SoilModel(small_config(friction=0.0))  # frictionless, as the dense preset settles
        s = m.system
        s.set_threads(threads, chunks=2)
        s.chooser = None
        s.vel[:] = np.random.default_rng(3).normal(0.0, 0.05, s.vel.shape)  # something to damp
        s.run(150, 0.0, m.dt_s, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, 2 * np.pi * 20.0, local_damping=0.4,
              check_energy=False)  # fmt: skip
        s.relax(100, s.new_fire_state(m.dt_s), 2.0 * m.dt_s, 0.02 * m.dt_s)
        ends.append(s)
    one, two = ends
    assert not one.tangential and two._threaded[0] == 1
    for a in ("pos", "vel", "force", "wall_hist"):
        np.testing.assert_array_equal(getattr(one, a), getattr(two, a), err_msg=a)
    start = SoilModel(small_config(friction=0.0)).system.pos
    assert np.isfinite(two.pos).all() and np.abs(two.pos - start).max() > 0.0  # it moved


def test_the_chunked_pass_equals_the_plain_serial_pass_to_round_off():
    chunked = SoilModel(small_config()).system
    chunked.set_threads(1, chunks=2)
    plain = SoilModel(small_config()).system
    plain.set_threads(1, chunks=1)
    a, b = chunked.compute_forces(1e-6), plain.compute_forces(1e-6)
    # compute_forces (the start of a run) is the plain pass in both: the chunks are the kernel's
    np.testing.assert_array_equal(a, b)
    for s in (chunked, plain):
        s.run(20, 0.0, 1e-6, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, 2 * np.pi * 20.0)
    scale = float(np.max(np.abs(plain.force)))
    np.testing.assert_allclose(chunked.force, plain.force, rtol=0, atol=1e-12 * scale)


def test_a_switch_mid_run_keeps_the_energy_balance():
    # GrainSystem.run checks the balance over each call (raises when the energy grows more than
    # the base's work): a run switching every call must pass it and end finite.
    s = run(0, switch_every=1, steps=200, calls=10)
    assert np.isfinite(s.vel).all() and np.isfinite(s._energy)


def test_the_automatic_run_reports_its_choice():
    # Each kernel call asks the chooser once, runs the pass it picked (the kernel's threaded
    # flag) and reports that call's cost under that same choice; its counts are those calls.
    m = SoilModel(small_config(numerics=Numerics(threads=0)))
    m.system.set_threads(0, chunks=2)
    assert m.system.threads == 0 and m.system.chooser is not None
    ch = m.system.chooser
    picked, ran, told = [], [], []
    pick, record = ch.threaded, ch.record

    def threaded():
        picked.append(pick())
        return picked[-1]

    def recorded(threaded, cost):
        ran.append(bool(m.system._threaded[0]))
        told.append((threaded, cost))
        record(threaded, cost)

    ch.threaded, ch.record = threaded, recorded
    for k in range(2 * TRIAL_FIRST):  # one kernel call per communication step
        m.advance(k * 1e-3, 1e-3)
    assert len(picked) == 2 * TRIAL_FIRST
    assert ran == picked and [t for t, _ in told] == picked
    assert all(cost > 0 and math.isfinite(cost) for _, cost in told)
    assert ch.calls == {False: picked.count(False), True: picked.count(True)}
    # it starts on this thread (never slower than the safe choice) until its first trial
    assert picked[:TRIAL_FIRST] == [False] * TRIAL_FIRST


@pytest.mark.parametrize("n, threads, chunks, chooser", [
    (240, 0, 1, False), (240, 1, 1, False), (240, 2, 2, False),
    (CHUNKED_MIN_GRAINS, 0, 2, True), (CHUNKED_MIN_GRAINS, 1, 2, False), (CHUNKED_MIN_GRAINS, 2, 2, False),
    (CHUNKED_MIN_GRAINS, 3, 3, False),
])  # fmt: skip
def test_small_deposits_keep_the_plain_pass_and_large_ones_sum_in_two_chunks(n, threads, chunks, chooser):
    # Below CHUNKED_MIN_GRAINS two threads never pay (500 grains: 0.81x), and the plain pass is
    # the fastest one-thread pass: threads 0 and 1 run it, and automatic never tries threads.
    side = int(np.ceil(np.sqrt(n)))
    pos = np.array([(0.021 * (k % side) + 0.011, 0.021 * (k // side) + 0.011) for k in range(n)])
    s = system(pos, np.full(n, 0.01), width=0.021 * side)
    s.set_threads(threads)
    assert s.chunks == chunks and (s.chooser is not None) is chooser


def feed(ch, cost_of, calls):
    """Drive the chooser ``calls`` times with per-setting costs ``cost_of(call, threaded)``."""
    picks = []
    for c in range(calls):
        t = ch.threaded()
        picks.append(t)
        ch.record(t, cost_of(c, t))
    return picks


def test_the_chooser_takes_two_threads_when_they_pay():
    ch = ThreadChooser(True, cores=2, load=lambda: 1.0)
    picks = feed(ch, lambda c, t: 0.7 if t else 1.0, 100)
    assert not picks[0] and ch.current is True and ch.switches == 1
    assert sum(picks) >= 90  # after the first trial, threaded (trials of one thread lose)


@pytest.mark.parametrize("collapse", [1.2, 5.0, 40.0])
def test_the_chooser_keeps_one_thread_when_two_collapse_and_tries_ever_less_often(collapse):
    # Two threads beside a busy process: 1/5 to 1/40 of one thread here (soil_fmu.threads).
    ch = ThreadChooser(True, cores=2, load=lambda: 1.0)
    picks = feed(ch, lambda c, t: collapse if t else 1.0, 3000)
    assert ch.current is False and ch.switches == 0
    threaded = [c for c, t in enumerate(picks) if t]
    trials = threaded[:: T.TRIAL_CALLS]  # each trial's first call
    assert threaded == [c + k for c in trials for k in range(T.TRIAL_CALLS)]  # its calls in a row
    assert trials[0] == TRIAL_FIRST - 1
    assert (np.diff(trials) >= 2 * TRIAL_FIRST * 2 ** np.arange(len(trials) - 1)).all()
    assert len(trials) <= 2 or np.diff(trials).min() >= T.TRIAL_CALLS * (collapse - 1) / BUDGET
    cost = sum(collapse if t else 1.0 for t in picks) / len(picks)
    assert cost < 1.0 / 0.95  # within 5 % of one thread over a 3000-call run (the paper's run)


def test_a_trial_does_not_judge_the_switch_itself():
    # The first call with the other setting pays for the switch (the pool waking, the other
    # core's caches filling): 33 ns against 25 ns for the next ones and 32 ns on one thread.
    ch = ThreadChooser(True, cores=2, load=lambda: 1.0)
    last = {"t": False}

    def cost(c, t):
        first = t != last["t"]
        last["t"] = t
        return (1.03 if first else 0.78) if t else 1.0

    picks = feed(ch, cost, 100)
    assert ch.current is True and ch.switches == 1
    assert picks[TRIAL_FIRST - 1 : TRIAL_FIRST + 1] == [True, True] and sum(picks) >= 90


def test_no_trial_of_two_threads_while_every_core_is_busy():
    ch = ThreadChooser(True, cores=2, load=lambda: 2.1)  # this run and a competitor
    assert not any(feed(ch, lambda c, t: 0.5 if t else 1.0, 200)) and ch.trials == 0


def test_the_load_counts_other_processes_now_not_over_the_last_minute():
    """OthersLoad: 1 (this run) + the cores others kept busy over the last window - busy time
    less this process's CPU time - and nothing of a window gone by."""
    clock = {"t": 0.0, "busy": 0.0, "own": 0.0, "samples": 0}

    def sample():
        clock["samples"] += 1
        return clock["t"], clock["busy"], clock["own"]

    load = T.OthersLoad(sample=sample, clock=lambda: clock["t"])

    def advance(seconds, busy_cores, own_cores):
        clock["t"] += seconds
        clock["busy"] += seconds * busy_cores
        clock["own"] += seconds * own_cores
        return load()

    assert math.isnan(advance(0.02, 2.0, 2.0))  # no window yet: not measured
    assert advance(0.04, 2.0, 2.0) == pytest.approx(1.0)  # the first window, a short one: nobody else
    assert advance(0.5, 2.0, 1.0) == pytest.approx(2.0)  # a competitor beside this one thread
    assert advance(0.1, 1.0, 1.0) == pytest.approx(2.0)  # a window too short: the last value
    assert clock["samples"] == 3  # ... and the counters not read: the clock alone said so
    assert advance(0.4, 1.0, 1.0) == pytest.approx(1.0)  # it left: seen at the next window
    assert advance(60.0, 1.5, 1.0) == pytest.approx(1.5)


def test_a_busy_process_shows_in_the_load_within_a_window():
    busy = subprocess.Popen(["yes"], stdout=subprocess.DEVNULL)
    try:
        load = T.OthersLoad()
        time.sleep(T.LOAD_WINDOW_S + 0.2)
        assert load() > 1.5  # 'yes' keeps a core (of two or more) busy
    finally:
        busy.kill()
        busy.wait()
    load = T.OthersLoad()
    time.sleep(T.LOAD_WINDOW_S + 0.2)
    assert load() >= 1.0  # never below this run's own thread


def test_a_competitor_that_starts_sends_the_chooser_back_to_one_thread_at_once():
    ch = ThreadChooser(True, cores=2, load=lambda: 1.0)
    busy_from = 200
    picks = feed(ch, lambda c, t: (0.7 if c < busy_from else 0.7 * 10 * SURGE) if t else 1.0, 400)
    assert sum(picks[50:busy_from]) >= 0.9 * (busy_from - 50)  # threaded, bar trials of one
    assert not any(picks[busy_from + 2 :])  # back within two calls, and no new trial soon after
    assert ch.current is False and ch.interval >= (10 * SURGE * 0.7 - 1) / BUDGET


def test_one_slow_threaded_call_is_a_hiccup_not_a_competitor():
    # The paper's run on an idle machine: now and then one threaded call takes 2-5x (a core taken
    # for a few ms). Judged against that call, a trial of one thread won and the run went to one
    # thread until the next trial of two: one slow call alone must change nothing.
    ch = ThreadChooser(True, cores=2, load=lambda: 1.0)
    hiccups = {60, 130, 131 + 40, 250}
    picks = feed(ch, lambda c, t: (0.7 * 4 * SURGE if c in hiccups else 0.7) if t else 1.0, 300)
    assert ch.switches == 1 and ch.current is True  # the first trial's switch only
    assert sum(picks[10:]) >= 0.97 * 290  # threaded, bar the scheduled trials of one thread
    assert ch.recent[True] == pytest.approx(0.7)  # the hiccups not averaged in


def test_no_trial_of_two_threads_before_the_load_is_measured():
    # A run's first quarter second has no load measured: beside a busy process a trial of two
    # threads there won against one thread's first, cold call (the paper's soil beside `yes`:
    # automatic 0.79x one thread).
    ch = ThreadChooser(True, cores=2, load=lambda: math.nan)
    assert not any(feed(ch, lambda c, t: 0.5 if t else 1.0, 50)) and ch.trials == 0


def test_the_runs_first_call_is_not_judged():
    # It pays one-off costs (caches cold, the first list): averaged in, two threads that are
    # slower won their first trial.
    ch = ThreadChooser(True, cores=2, load=lambda: 1.0)
    feed(ch, lambda c, t: 1.2 if t else (4.0 if c == 0 else 1.0), 3 * TRIAL_FIRST)
    assert ch.trials >= 1 and ch.switches == 0 and ch.current is False


def test_no_second_core_no_trials():
    ch = ThreadChooser(False, cores=2, load=lambda: 1.0)
    assert not any(feed(ch, lambda c, t: 0.1 if t else 1.0, 50)) and ch.trials == 0


@pytest.mark.parametrize("gain", [0.97, 1.02])
def test_a_trial_must_win_clearly(gain):
    ch = ThreadChooser(True, cores=2, load=lambda: 1.0)
    feed(ch, lambda c, t: gain if t else 1.0, 50)
    assert ch.current is (gain < WIN)


@pytest.mark.parametrize("asked, used", [(None, 1), (2, 2), (0, 0)])
def test_study_workers_run_one_thread_unless_the_scene_says(asked, used):
    from master.studies.members import job_plan
    from tests.deposits import SMALL_SOIL

    soil = dict(SMALL_SOIL) if asked is None else {**SMALL_SOIL, "threads": asked}
    plan = job_plan({"data": {"run": {"duration_s": 0.01, "step_s": 1e-3}, "soil": soil}, "name": "m",
                     "base_dir": None})  # fmt: skip
    assert plan.soil["threads"] == used
