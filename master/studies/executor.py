"""Running a study's jobs: serially, on a local Dask cluster, or on any cluster by its address.

Members run as normal co-simulations through the FMUs, each inside a Dask worker: by default a
LocalCluster of processes, one per core, one thread each (the soil FMU then runs single
threaded: OpenMP-threaded runs side by side collapse on a small machine); ``scheduler`` any
existing cluster; ``serial`` in this process. The driver builds the FMUs once and sends their
bytes to the workers as a task's result, so a worker on another machine needs the installed
package, not this checkout, and never builds. Each distinct deposit is settled once (a task of
its own) before the members that use it start.
"""

import hashlib
import logging
import math
import os
import signal
import sys
import threading
import time
import traceback
from contextlib import contextmanager
from pathlib import Path

from master.cosim.component import Component
from master.cosim.interrupt import Interrupt, interruptible
from master.cosim.run import run_cosim
from master.fmu.build import FRAME, SOIL, ensure_fmu
from master.output.rundir import summary
from sandframe_common.atomic import atomic_write
from sandframe_common.bootstrap import cache_root
from sandframe_common.errors import ConfigError, SetupError

from .members import Member, job_plan, key_hash


def _fmu_files(fmus: dict[str, bytes]) -> dict[str, str]:
    """The driver's FMUs as files in this machine's cache (written once, atomically)."""
    out = {}
    for model, blob in fmus.items():
        folder = cache_root() / "fmus" / hashlib.sha256(blob).hexdigest()[:16]
        path = folder / f"{model}.fmu"
        if not path.exists():
            atomic_write(path, lambda p, b=blob: p.write_bytes(b), make_parents=True)
        out[model] = str(path)
    return out


def settle_deposit(job: dict, fmus: dict[str, bytes]) -> str:
    """Settle (or find in the cache) the deposit of a job's soil, through the soil FMU."""
    try:
        plan = job_plan(job)
        if plan.soil is None:
            return "no soil"
        path = _fmu_files({"SoilDeposit": fmus["SoilDeposit"]})["SoilDeposit"]
        with Component(Path(path), "soil", plan.soil_parameters()):
            pass
        return "settled"
    except Exception as err:  # noqa: BLE001 - the job reports it with the member
        return f"settling failed: {err}"


def _fmus_task(fmus: dict[str, bytes]) -> dict[str, bytes]:
    return fmus


def run_job(job: dict, fmus: dict[str, bytes], _settled=None) -> dict:
    """One co-simulation (a soil run and its structures). Never raises: a failure is an outcome."""
    t0, started, cpu0 = time.perf_counter(), time.time(), time.process_time()
    try:
        plan = job_plan(job)
        result = run_cosim(plan, progress=False, fmus=_fmu_files(fmus))
        info = summary(result)
        ok = bool(info["complete"])
        return {
            "status": "ok" if ok else ("interrupted" if result.interrupted else "failed"),
            "message": "" if ok else info["message"],
            "time_s": result.time_s,
            "signals": result.signals,
            "info": {
                k: info.get(k)
                for k in (
                    "n_grains",
                    "dem_dt_s",
                    "settled_height_m",
                    "startup_wall_s",
                    "stepping_wall_s",
                    "probe_heights_m",
                    "surface_band_height_m",
                    "deposit",
                    "base_contact",
                    "fixed_grains",
                    "frequencies_hz",
                    "sway_frequencies_hz",
                )  # fmt: skip
                if k in info
            },
            "wall_s": time.perf_counter() - t0,
            "worker_pid": os.getpid(),
            "started_unix_s": started,
            "ended_unix_s": time.time(),
            "cpu_s": time.process_time() - cpu0,  # below wall_s: the worker waited for a core
        }
    except Exception as err:  # noqa: BLE001 - recorded with the member, the study goes on
        last = traceback.format_exception_only(type(err), err)[-1].strip()
        return {
            "status": "failed",
            "message": last,
            "wall_s": time.perf_counter() - t0,
            "worker_pid": os.getpid(),
        }


class Progress:
    """Members done / total with failures and an ETA, one line per finished job; ``enabled`` may
    be a callable ``report(done, total)``, called instead of the line."""

    def __init__(self, total: int, done: int, enabled, what: str = "study", unit: str = "members"):
        self.total, self.done, self.failed, self.enabled = total, done, 0, bool(enabled)
        self.report = enabled if callable(enabled) else None
        self.start, self.done0 = time.perf_counter(), done
        self.what, self.unit = what, unit

    def update(self, records: list[dict]) -> None:
        """Count finished members, report the ones not ok, print progress with an ETA."""
        for rec in records:
            self.done += 1
            if rec["status"] != "ok":
                self.failed += 1
                print(f"sandframe: {self.unit[:-1]} {rec['key']} ({_label(rec)}) {rec['status']}: "
                      f"{rec['message']}", file=sys.stderr)  # fmt: skip
        if not self.enabled:
            return
        if self.report is not None:
            self.report(self.done, self.total)
            return
        elapsed = time.perf_counter() - self.start
        new = self.done - self.done0
        eta = elapsed / new * (self.total - self.done) if new else float("nan")
        eta_text = f", ETA {eta:.0f} s" if math.isfinite(eta) and self.done < self.total else ""
        print(f"{self.what}: {self.done}/{self.total} {self.unit} ({self.failed} not ok), {elapsed:.0f} s"
              f"{eta_text}", file=sys.stderr, flush=True)  # fmt: skip


def _label(rec: dict) -> str:
    m = Member(rec["key"], rec.get("point") or {}, rec.get("seed"), {})
    return m.label() + (f", seed {m.seed}" if m.seed is not None else "")


def build_fmus_bytes(needs_soil: bool, needs_frame: bool) -> dict[str, bytes]:
    """The FMUs a study needs, built here once, as bytes to send to the workers."""
    out = {}
    if needs_soil:
        out["SoilDeposit"] = ensure_fmu(SOIL).read_bytes()
    if needs_frame:
        out["CrackedFrame"] = ensure_fmu(FRAME).read_bytes()
    return out


# Dask takes a worker that sends no heartbeat for worker-ttl (5 min) as hung and restarts it: a
# study suspended longer (Ctrl-Z then fg, a laptop asleep, SIGSTOP) had every running and queued
# member's task restarted, and at the second such pause lost them (a 16 000-grain study, stopped
# twice for 5-7 min while its machine was measured, lost 7 of 8 members). A local cluster's
# workers are this machine's processes: the nanny sees one die, so no TTL is needed.
LOCAL_CLUSTER_CONFIG = {
    "distributed.scheduler.allowed-failures": 1,  # a worker that dies takes its task once, not twice
    "distributed.worker.daemon": False,
    "distributed.scheduler.worker-ttl": None,
}


def local_cluster(workers: int | None):
    """Processes, one thread each; a worker that dies takes its task with it once, not twice; a
    suspended study (no heartbeats) resumes without losing one."""
    import dask
    from distributed import LocalCluster

    n = workers or os.cpu_count() or 1
    # The worker processes start with SIGINT ignored (and keep it across their exec): a
    # terminal's Ctrl-C reaches the whole process group, and each worker printed a traceback of
    # its own over the driver's one line; the driver takes the Ctrl-C, keeps what finished and
    # closes them.
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        with dask.config.set(LOCAL_CLUSTER_CONFIG):
            return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                                silence_logs=40)  # fmt: skip
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)


SCHEDULER_TIMEOUT_S = 15.0  # how long a scheduler address may take to answer


def check_scheduler_address(address: str) -> str:
    """A scheduler address as Dask takes it ('tcp://host:port', 'tls://...', 'inproc://...' or
    'host:port'); anything else is refused naming the value and the form."""
    import re

    text = str(address).strip()
    if not re.fullmatch(r"((tcp|tls|ucx|inproc|ws|wss)://)?[\w.\-\[\]:]+:\d{1,5}(/.*)?", text):
        raise ConfigError(
            f"--scheduler = {address!r} is not allowed: expected a Dask scheduler address such as "
            "tcp://host:8786"
        )
    return text


def connect(scheduler: str):
    """A client of an existing scheduler, or a refusal naming the address within
    SCHEDULER_TIMEOUT_S (an address that answers something else - a web server - is refused
    too: it used to hang for 60 s and end in a traceback, or ask to allocate 3 EiB)."""
    import threading

    from distributed import Client

    address = check_scheduler_address(scheduler)
    box: dict = {}

    def attempt():  # in a thread: a server that is no scheduler can hold the handshake forever
        try:
            box["client"] = Client(address, set_as_default=False, timeout=SCHEDULER_TIMEOUT_S)
        except BaseException as err:  # noqa: BLE001 - handed to the caller below
            box["error"] = err

    thread = threading.Thread(target=attempt, daemon=True, name="sandframe-scheduler-connect")
    thread.start()
    thread.join(SCHEDULER_TIMEOUT_S + 5.0)
    if thread.is_alive():
        raise SetupError(
            f"--scheduler {address}: no Dask scheduler answered there within {SCHEDULER_TIMEOUT_S + 5:g} s "
            "(something listens, but does not speak Dask's protocol); check the address"
        )
    if "client" in box:
        return box["client"]
    try:
        raise box["error"]
    except (OSError, TimeoutError, MemoryError, ValueError, EOFError) as err:
        raise SetupError(
            f"--scheduler {address}: no Dask scheduler answered there within {SCHEDULER_TIMEOUT_S:g} s "
            f"({type(err).__name__}: {str(err)[:200]}); start one with `dask scheduler`, or check the address"
        ) from None
    except Exception as err:  # noqa: BLE001 - a protocol mismatch surfaces as anything
        raise SetupError(
            f"--scheduler {address}: what answered there is not a Dask scheduler "
            f"({type(err).__name__}: {str(err)[:200]})"
        ) from None


@contextmanager
def _client(workers, scheduler, futures: dict):
    """A Dask client on ``scheduler``, or on a local cluster started (and stopped) here;
    on the way out, whatever is still in ``futures`` is cancelled."""
    from distributed import Client

    cluster = None if scheduler else local_cluster(workers)
    if scheduler:
        client = connect(scheduler)
    else:
        client = Client(cluster, set_as_default=False)
    quieted = {}
    try:
        yield client
    except KeyboardInterrupt:
        # Ctrl-C inside one of Dask's sync calls can leave a callback that fails in Dask's own
        # code as the loop stops (distributed.utils.sync's cancel: "cannot access free variable
        # 'future'"), logged by tornado as a traceback under our message (seen about one Ctrl-C in
        # five): quiet while this client and cluster close, as they were going to.
        for name in ("tornado.application", "distributed"):
            quieted[name] = logging.getLogger(name).level
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)
        raise
    finally:
        for fut in futures:
            fut.cancel()
        if cluster is not None:
            # Our local cluster's workers go quiet before it closes: a worker whose heartbeat
            # meets the closing scheduler logged a traceback of Dask's over the driver's
            # message (seen after Ctrl-C). What a member met is in its outcome, not in a log.
            try:
                client.run(_quiet_logs)
            except Exception:  # noqa: BLE001, S110 - a worker already gone has nothing to say
                pass
        client.close()
        if cluster is not None:
            cluster.close()
        for name, level in quieted.items():  # a notebook's later studies log as before
            logging.getLogger(name).setLevel(level)


def _quiet_logs() -> None:
    """On a worker of our local cluster as it closes: Dask's shutdown races are not reported."""
    import logging

    logging.getLogger("distributed").setLevel(logging.CRITICAL)


def execute(jobs: dict[str, dict], on_result, *, workers=None, scheduler=None, serial=False,
            fmus: dict[str, bytes]) -> None:  # fmt: skip
    """Run ``jobs`` (job key -> job) and call ``on_result(job_key, result)`` in this process as
    each one finishes. Ctrl-C cancels what is running and raises KeyboardInterrupt."""
    if serial:
        with interruptible(announce=False):
            for jkey, job in jobs.items():
                res = run_job(job, fmus)
                on_result(jkey, res)
                if Interrupt.requested:
                    raise KeyboardInterrupt
        return
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    futures = {}
    with _client(workers, scheduler, futures) as client:
        # The FMUs as a task of their own, not scattered data: scattered data dies with the
        # workers that hold it (seen: one killed worker cancelled every member, "already
        # forgotten"); a task's result the scheduler can compute again on a new worker.
        blobs = client.submit(_fmus_task, fmus, key=f"fmus-{key_hash(sorted(fmus))}", pure=False)
        settled = {}
        for jkey, job in jobs.items():
            if "soil" in job["data"]:
                dkey = key_hash(job["data"]["soil"])
                if dkey not in settled:
                    settled[dkey] = client.submit(
                        settle_deposit, job, blobs, key=f"settle-{dkey}", pure=False
                    )
                dep = settled[dkey]
            else:
                dep = None
            fut = client.submit(run_job, job, blobs, dep, key=f"member-{jkey}", pure=False, retries=0)
            futures[fut] = jkey
        for fut in as_completed(list(futures), loop=client.loop):
            jkey = futures[fut]
            try:
                res = fut.result()
            except KilledWorker as err:
                res = {"status": "lost", "message": f"its worker died twice ({err})"}
            except Exception as err:  # noqa: BLE001 - run_job never raises: this is the cluster's
                # (a cancelled future, a lost connection, a worker that cannot import sandframe):
                # not an outcome of the member, so 'lost', and the same command runs it again
                res = {
                    "status": "lost",
                    "message": traceback.format_exception_only(type(err), err)[-1].strip(),
                }
            on_result(jkey, res)


def map_tasks(fn, items: dict, on_result, *, workers=None, scheduler=None, serial=False, waves=None) -> None:
    """``on_result(key, fn(item))`` for every item, on Dask (or serially), as each finishes.

    ``waves``: optional list of item-key lists run one after another (e.g. settle deposits
    first); by default one wave. A task that raises is reported as ``{"error": message}``."""
    waves = waves or [list(items)]

    def safe(item):
        try:
            return fn(item)
        except Exception as err:  # noqa: BLE001 - reported with its item
            return {"error": traceback.format_exception_only(type(err), err)[-1].strip()}

    if serial:
        for wave in waves:
            for key in wave:
                on_result(key, safe(items[key]))
        return
    from distributed import as_completed

    futures = {}
    with _client(workers, scheduler, futures) as client:
        for wave in waves:
            futures.clear()
            for k in wave:
                futures[client.submit(safe, items[k], key=f"task-{key_hash(k)}-{k}"[:120], pure=False)] = k
            for fut in as_completed(list(futures), loop=client.loop):
                try:
                    res = fut.result()
                except Exception as err:  # noqa: BLE001 - a worker that died twice
                    res = {"error": traceback.format_exception_only(type(err), err)[-1].strip()}
                on_result(futures[fut], res)
