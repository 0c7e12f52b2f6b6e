"""Cracked column / multi-storey lumped-mass frame under vertical base motion.

The physics core (config, crack, structure, newmark, model) imports no FMI
library; ``slave.py`` is the thin pythonfmu adapter over :class:`FrameModel`.
"""
