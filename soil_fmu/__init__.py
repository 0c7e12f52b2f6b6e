"""2D discrete-element sand deposit on a vertically shaken rigid base.

The physics core (config, kernels, packing, model) imports no FMI library;
``slave.py`` is the thin pythonfmu adapter over :class:`SoilModel`.
"""
