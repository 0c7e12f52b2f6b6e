"""2D discrete-element sand deposit on a vertically shaken rigid base.

The physics core (config, kernels, packing, model) imports no FMI library;
``slave.py`` is the thin pythonfmu adapter over :class:`SoilModel`.
"""

import os as _os

if not (_os.environ.get("NUMBA_THREADING_LAYER") or _os.environ.get("NUMBA_THREADING_LAYER_PRIORITY")):
    # Measured here on 2 cores, 4000 grains, 2 threads: OpenMP 2.9e7 grain-steps/s, TBB 1.7e7,
    # workqueue 7e6 (serial: 1.9e7). numba's default order would pick TBB where it is installed.
    import numba as _numba

    _numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]
