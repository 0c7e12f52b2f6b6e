import os
import tempfile

# Many tiny dense solves: multithreaded BLAS only adds overhead (and noise) here.
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

# Settled deposits are cached on disk; tests use their own cache so they start clean.
os.environ.setdefault("SANDFRAME_CACHE", tempfile.mkdtemp(prefix="sandframe-test-cache-"))


def pytest_sessionfinish(session, exitstatus):
    session.config._sandframe_exitstatus = int(exitstatus)


def pytest_unconfigure(config):
    # A loaded pythonfmu 0.7 binary may abort the process from its library destructor at exit
    # (cf. PythonFMU#229), which would turn a green run red. Results are reported by now.
    import sys

    if "fmpy.fmi2" in sys.modules and hasattr(config, "_sandframe_exitstatus"):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(config._sandframe_exitstatus)
