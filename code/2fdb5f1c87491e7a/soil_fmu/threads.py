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

How it chooses (:class:`ThreadChooser`): it times every kernel call against its work (the
grains, pairs and contacts it stepped, :func:`work_ns`); now and then
TRIAL_CALLS calls run with the other setting (a trial; the first pays for the switch and is not
judged), which is kept when its last call takes less than WIN x the time of the current one. A
trial that loses by a factor r puts the next one at least TRIAL_CALLS (r - 1) / BUDGET calls and
twice the last interval away (TRIAL_FIRST calls at first, at most TRIAL_MAX), and a switch puts
the trial of the setting it left TRIAL_CALLS (r - 1) / BUDGET calls away, so the slow calls of
trials cost about BUDGET of the run; a trial of two threads is not made while other processes
keep every other core busy (:class:`OthersLoad`: the cores busy in the last quarter second less
this process's own CPU time; not the 1-minute load average, which a run just ended keeps high for
a minute: back-to-back runs ran one thread on an idle machine); two threaded calls in a row that
take SURGE x their recent time (a competitor started) make the next call a trial at once. A call
is a communication step or a part of one (~20 ms at 4000 grains).
"""

import math
import os
import time

FORCE_CHUNKS = 2  # the force pass's summation order for threads = 0, 1 and 2 (one per core here)
# Below this many grains two threads did not pay on an idle machine and the plain one-chunk pass
# was the fastest (benchmarks/bench_threads.py; the measurement is in the performance log, "Two
# threads"), so threads 0 and 1 run the plain pass there and automatic never threads: every
# small deposit's numbers are those it always gave.
CHUNKED_MIN_GRAINS = 3000
TRIAL_FIRST = 4  # calls before the first trial, and after a switch
# A trial is this many calls, the last one judged: the first call with the other setting pays for
# the switch itself (the thread pool waking, the other core's caches filling), and judged alone it
# lost, so automatic kept one thread for most of a short run (performance log, "Threads on a
# shaken deposit").
TRIAL_CALLS = 2
TRIAL_MAX = 4096  # calls between trials at most (about 90 s at 4000 grains)
BUDGET = 0.02  # the share of a run that lost trials may cost
WIN = 0.95  # a trial is kept when it takes < WIN x the current setting's time per unit of work
# Two threaded calls in a row this much slower than their recent time call a trial at once. Not
# one: on an idle machine a threaded call now and then takes a few times its neighbours' time (a
# core taken for a few ms), and a trial of one thread judged against that one call won and sent
# the run to one thread until the next trial (performance log, "Threads on a shaken deposit").
SURGE = 2.0
RECENT = 0.3  # weight of the newest call in a setting's recent time (exponential average)


# What a kernel call costs on one thread, by what it does: a grain's row a step, a listed pair, a
# pair in touch, a list rebuild a grain (the weights benchmarks/bench_pass_costs.py measured; only
# their ratios matter: the chooser compares two settings' time per unit of this work). Not per
# grain-step: a shaken deposit's cost a grain-step swings as its top flies and lands, and judged
# per grain-step a trial of one thread in a light phase beat two threads' recent time from a heavy
# one (performance log, "Threads on a shaken deposit").
WORK_GRAIN_NS = 7.9
WORK_PAIR_NS = 2.2
WORK_CONTACT_NS = 8.0
WORK_REBUILD_NS = 173.0


def work_ns(n_grains: int, steps: int, pairs: int, contact_steps: float, rebuilds: int) -> float:
    """A kernel call's work [ns] as the one-thread cost model prices it: ``steps`` steps of
    ``n_grains`` grains with ``pairs`` listed pairs, ``contact_steps`` contacts summed over the
    steps, ``rebuilds`` list rebuilds."""
    return (
        steps * (n_grains * WORK_GRAIN_NS + pairs * WORK_PAIR_NS)
        + contact_steps * WORK_CONTACT_NS
        + rebuilds * n_grains * WORK_REBUILD_NS
    )


def cores_available() -> int:
    """CPU cores this process may run on (its affinity, else the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


LOAD_WINDOW_S = 0.25  # OthersLoad measures over at least this long (/proc/stat counts 10 ms ticks)
# ... and its first window this long: until then no trial of two threads is made, and a short run
# (a benchmark's second of wall time) should not spend a quarter of it waiting. Five ticks a core
# tell a busy core (1) from an idle one (0) against the threshold of a half.
LOAD_FIRST_WINDOW_S = 0.05


def _load_average() -> float:
    """The machine's 1-minute load average (runnable threads), 0 where the OS has none."""
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):
        return 0.0


def _cpu_sample():
    """(monotonic time [s], CPU seconds busy on the whole machine, this process's CPU seconds), or
    None where the OS has no /proc/stat. Busy: user, nice, system, irq, softirq and steal (a
    core the hypervisor gave to another guest is not ours to use either)."""
    try:
        with open("/proc/stat", "rb") as f:
            fields = f.readline().split()
    except OSError:
        return None
    if not fields or fields[0] != b"cpu" or len(fields) < 9:
        return None
    user, nice, system, idle, iowait, irq, softirq, steal = (int(x) for x in fields[1:9])
    own = os.times()
    busy = (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")
    return time.monotonic(), busy, own.user + own.system


class OthersLoad:
    """The load on the cores as :meth:`ThreadChooser.threaded` weighs it, in runnable threads
    with this run counted as one: 1 + the cores other processes kept busy over the last window
    of at least LOAD_WINDOW_S (the machine's busy time less this process's own CPU time, its
    threads' spinning included). It sees a competitor start or stop within a window, where the
    1-minute load average lags by a minute; where the OS has no /proc/stat, that average. Until
    its first window (LOAD_FIRST_WINDOW_S) has passed it says NaN: not measured.
    ``sample``: a callable as :func:`_cpu_sample`, and ``clock`` the clock of its first field
    (tests; by default time.monotonic): within a window only the clock is read, so a run's
    kernel calls (every few ms) read /proc/stat and the process times once a window, not each."""

    def __init__(self, sample=None, clock=None):
        self.sample = sample or _cpu_sample
        self.clock = clock if clock is not None else (time.monotonic if sample is None else None)
        self.last = self.sample()
        self.value = math.nan  # not measured yet: a trial of two threads waits for a window

    def __call__(self) -> float:
        window = LOAD_FIRST_WINDOW_S if math.isnan(self.value) else LOAD_WINDOW_S
        if self.last is not None and self.clock is not None and self.clock() - self.last[0] < window:
            return self.value
        now = self.sample()
        if now is None or self.last is None:
            return _load_average()
        wall = now[0] - self.last[0]
        if wall >= window:
            others = ((now[1] - self.last[1]) - (now[2] - self.last[2])) / wall
            self.value = 1.0 + max(0.0, others)
            self.last = now
        return self.value


class ThreadChooser:
    """Before each kernel call :meth:`threaded` says whether the force pass uses the threads;
    after it :meth:`record` takes the call's time per unit of work (:func:`work_ns`).
    ``can_thread`` False (one core, or numba with one thread) keeps it on this thread. ``calls``
    and ``switches`` count what it did (benchmarks/bench_threads.py reports them)."""

    def __init__(self, can_thread: bool, cores: int | None = None, load=None):
        self.can_thread = bool(can_thread)
        self.cores = cores_available() if cores is None else int(cores)
        self.load = load if load is not None else OthersLoad()
        self.current = False  # start on this thread: never slower than the safe choice
        self.recent = {False: math.nan, True: math.nan}
        self.interval = TRIAL_FIRST
        self.since_trial = 0
        self.trial = False
        self.trial_calls = 0  # calls made in the present trial
        self.calls = {False: 0, True: 0}
        self.trials = 0
        self.switches = 0
        self.surged = False  # the last threaded call took SURGE x its recent time

    def threaded(self) -> bool:
        """The setting of the next call: the current one, or the other on a trial."""
        if not self.can_thread:
            self.trial = False
            return False
        load = self.load()  # every call: the measuring window stays the last quarter second
        if self.trial:  # a trial's next call
            return not self.current
        self.since_trial += 1
        self.trial = self.since_trial >= self.interval
        if self.trial and not self.current and not load <= self.cores - 0.5:
            # Every core is busy (this run counts one), or the load is not measured yet (the run's
            # first LOAD_FIRST_WINDOW_S): two threads would wait on a competitor.
            self.trial = False
            self.since_trial = 0
        self.trial_calls = 0
        return self.current != self.trial

    def record(self, threaded: bool, cost: float) -> None:
        """The call just made with ``threaded`` took ``cost``: its time per unit of work (any
        unit, the same for every call: the chooser compares ratios)."""
        c = float(cost)
        if not (c > 0.0 and math.isfinite(c)):
            return
        self.calls[threaded] += 1
        if self.calls[False] + self.calls[True] == 1 and not self.trial:
            return  # the run's first call pays one-off costs (caches cold): judged by it, threads won
        if self.trial:
            self.trial_calls += 1
            if self.trial_calls < TRIAL_CALLS:
                return  # the switch's own cost: not judged
            self.trial = False
            self.trials += 1
            self.since_trial = 0
            mine = self.recent[self.current]
            self.recent[threaded] = c
            if not c < WIN * mine:  # nan (nothing timed yet) keeps the current setting
                lost = c / mine - 1.0 if mine > 0.0 else 0.0
                self.interval = min(max(2 * self.interval, math.ceil(TRIAL_CALLS * lost / BUDGET)), TRIAL_MAX)
                return
            self.current = threaded
            self.switches += 1
            # the next trial is of the setting just left, which costs mine / c of the new one
            self.interval = min(
                max(TRIAL_FIRST, math.ceil(TRIAL_CALLS * (mine / c - 1.0) / BUDGET)), TRIAL_MAX
            )
            return
        prev = self.recent[threaded]
        if threaded and c > SURGE * prev:
            if self.surged:  # the second slow call in a row: a competitor, a new regime
                self.surged = False
                self.recent[threaded] = c  # not noise to average away
                self.since_trial = self.interval  # try this thread alone next call
            else:  # one slow call alone is a hiccup (a core taken for a few ms): wait for the next
                self.surged = True
            return
        self.surged = False
        self.recent[threaded] = c if math.isnan(prev) else (1.0 - RECENT) * prev + RECENT * c
