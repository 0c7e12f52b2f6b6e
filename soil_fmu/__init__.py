"""2D discrete-element sand deposit on a vertically shaken rigid base.

The physics core (config, kernels, packing, model) imports no FMI library;
``slave.py`` is the thin pythonfmu adapter over :class:`SoilModel`.
"""

import os as _os

# numba's OpenMP layer here is GNU libgomp, whose idle threads spin: two threaded runs on two
# cores, or one beside any busy process, fell to 1/30 of one thread (the review's measurement).
# With no spinning the second thread sleeps while it waits, so the automatic thread count never
# loses to one thread under load (benchmarks/bench_threads.py measures both, idle and loaded).
# libgomp reads this when it loads (at numba's first parallel launch); a user's setting wins.
_os.environ.setdefault("GOMP_SPINCOUNT", "0")

if not (_os.environ.get("NUMBA_THREADING_LAYER") or _os.environ.get("NUMBA_THREADING_LAYER_PRIORITY")):
    # Measured here on 2 cores, 4000 grains, 2 threads: OpenMP 2.9e7 grain-steps/s, TBB 1.7e7,
    # workqueue 7e6 (serial: 1.9e7). numba's default order would pick TBB where it is installed.
    import numba as _numba

    _numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]
