import os
import tempfile

# Many tiny dense solves: multithreaded BLAS only adds overhead (and noise) here.
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

# Settled deposits are cached on disk; tests use their own cache so they start clean.
os.environ.setdefault("SANDFRAME_CACHE", tempfile.mkdtemp(prefix="sandframe-test-cache-"))


import pytest  # noqa: E402


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """With SANDFRAME_REQUIRE_EXTRAS=1 (CI sets it), a test skipped because one of the project's
    extras is not installed fails instead: CI installs them, so such a skip means a check that
    should have run did not (an OpenSeesPy or pystrata comparison silently gone)."""
    outcome = yield
    report = outcome.get_result()
    if os.environ.get("SANDFRAME_REQUIRE_EXTRAS") != "1" or not report.skipped or call.excinfo is None:
        return
    reason = str(getattr(call.excinfo.value, "msg", call.excinfo.value))
    if "extra" in reason and "not installed" in reason:
        report.outcome = "failed"
        report.longrepr = f"SANDFRAME_REQUIRE_EXTRAS=1 and the test was skipped: {reason}"


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """The same for a module skipped whole at import (``pytest.importorskip`` at the top)."""
    outcome = yield
    report = outcome.get_result()
    if os.environ.get("SANDFRAME_REQUIRE_EXTRAS") != "1" or not report.skipped:
        return
    reason = str(report.longrepr[-1] if isinstance(report.longrepr, tuple) else report.longrepr)
    if "extra" in reason and "not installed" in reason:
        report.outcome = "failed"
        report.longrepr = f"SANDFRAME_REQUIRE_EXTRAS=1 and the module was skipped: {reason}"
