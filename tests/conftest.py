import os
import tempfile

# Many tiny dense solves: multithreaded BLAS only adds overhead (and noise) here.
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

# Settled deposits are cached on disk; tests use their own cache so they start clean.
os.environ.setdefault("SANDFRAME_CACHE", tempfile.mkdtemp(prefix="sandframe-test-cache-"))
