"""Automatic force-pass threads: one thread or two, whichever is faster now, at no cost in
reproducibility.

Why a choice at run time: on this 2-core machine numba's OpenMP layer (GNU libgomp) spin-waits,
so two threads give 1.3-1.7x one thread when the machine is idle and collapse to 1/7-1/40 of it
beside any busy process (a second terminal, a study worker, a CI neighbour), and on small
deposits a parallel region costs more than it saves. No fixed setting wins both.

Why it is free: from CHUNKED_MIN_GRAINS grains the force pass sums the grains in FORCE_CHUNKS
chunks whichever runs them - the threads, one chunk each, or this thread, chunk after chunk
(soil_fmu.kernels.compute_forces with n_chunks) - so a run's numbers are bit-identical with one
thread or two, and the choice may follow the load without a result depending on it
(tests/unit/test_threads.py).

How it chooses (:class:`ThreadChooser`): it times every kernel call per grain-step; now and then
one call runs with the other setting (a trial), which is kept when it takes less than WIN x the
time of the current one. A trial that loses by a factor r puts the next one at least
(r - 1) / BUDGET calls and twice the last interval away (TRIAL_FIRST calls at first, at most
TRIAL_MAX), and a switch puts the trial of the setting it left (r - 1) / BUDGET calls away, so
the slow calls of trials cost about BUDGET of the run; a trial of two
threads is not made while the machine's load average says every core is taken; a threaded call
that suddenly takes SURGE x its recent time (a competitor started) makes the next call a trial
at once. A call is a communication step or a part of one (~20 ms at 4000 grains).
"""

import math
import os

FORCE_CHUNKS = 2  # the force pass's summation order for threads = 0, 1 and 2 (one per core here)
# Below this many grains two threads did not pay on an idle machine and the plain one-chunk pass
# was the fastest (benchmarks/bench_threads.py, idle, best of 2-3: two threads 0.81x, 0.82x and
# 0.95x one at 500, 1000 and 2000 grains, 1.68x at 4000; the chunked pass 0.88x and 0.93x the
# plain one at 500 and 1000 grains), so threads 0 and 1 run the plain pass there and automatic
# never threads: every small deposit's numbers are those it always gave.
CHUNKED_MIN_GRAINS = 3000
TRIAL_FIRST = 4  # calls before the first trial, and after a switch
TRIAL_MAX = 4096  # calls between trials at most (about 90 s at 4000 grains)
BUDGET = 0.02  # the share of a run that lost trials may cost
WIN = 0.95  # a trial is kept when it takes < WIN x the current setting's time per grain-step
SURGE = 2.0  # a threaded call this much slower than its recent time calls a trial at once
RECENT = 0.3  # weight of the newest call in a setting's recent time (exponential average)


def cores_available() -> int:
    """CPU cores this process may run on (its affinity, else the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _load_average() -> float:
    """The machine's 1-minute load average (runnable threads), 0 where the OS has none."""
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):
        return 0.0


class ThreadChooser:
    """Before each kernel call :meth:`threaded` says whether the force pass uses the threads;
    after it :meth:`record` takes the call's seconds per grain-step. ``can_thread`` False (one
    core, or numba with one thread) keeps it on this thread. ``calls`` and ``switches`` count
    what it did (the run's summary reports them)."""

    def __init__(self, can_thread: bool, cores: int | None = None, load=None):
        self.can_thread = bool(can_thread)
        self.cores = cores_available() if cores is None else int(cores)
        self.load = load if load is not None else _load_average
        self.current = False  # start on this thread: never slower than the safe choice
        self.recent = {False: math.nan, True: math.nan}
        self.interval = TRIAL_FIRST
        self.since_trial = 0
        self.trial = False
        self.calls = {False: 0, True: 0}
        self.trials = 0
        self.switches = 0

    def threaded(self) -> bool:
        """The setting of the next call: the current one, or the other on a trial."""
        if not self.can_thread:
            self.trial = False
            return False
        self.since_trial += 1
        self.trial = self.since_trial >= self.interval
        if self.trial and not self.current and self.load() > self.cores - 0.5:
            # Every core is busy (this run counts one): two threads would wait on a competitor.
            self.trial = False
            self.since_trial = 0
        return self.current != self.trial

    def record(self, threaded: bool, seconds_per_grain_step: float) -> None:
        """The call just made with ``threaded`` took ``seconds_per_grain_step``."""
        c = float(seconds_per_grain_step)
        if not (c > 0.0 and math.isfinite(c)):
            return
        self.calls[threaded] += 1
        if self.trial:
            self.trial = False
            self.trials += 1
            self.since_trial = 0
            mine = self.recent[self.current]
            self.recent[threaded] = c
            if not c < WIN * mine:  # nan (nothing timed yet) keeps the current setting
                lost = c / mine - 1.0 if mine > 0.0 else 0.0
                self.interval = min(max(2 * self.interval, math.ceil(lost / BUDGET)), TRIAL_MAX)
                return
            self.current = threaded
            self.switches += 1
            # the next trial is of the setting just left, which costs mine / c of the new one
            self.interval = min(max(TRIAL_FIRST, math.ceil((mine / c - 1.0) / BUDGET)), TRIAL_MAX)
            return
        prev = self.recent[threaded]
        self.recent[threaded] = c if math.isnan(prev) else (1.0 - RECENT) * prev + RECENT * c
        if threaded and c > SURGE * prev:
            self.recent[threaded] = c  # a new regime, not noise to average away
            self.since_trial = self.interval  # a competitor: try this thread alone next call
