import os

# Many tiny dense solves: multithreaded BLAS only adds overhead (and noise) here.
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")
