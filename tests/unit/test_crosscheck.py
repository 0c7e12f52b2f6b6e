"""The pystrata comparison's pieces: the prediction through the DEM's own estimator, the H1
error bound, the layers given to pystrata."""

import numpy as np
import pytest

from master.analysis.column import continuum_transfer
from master.analysis.crosscheck import filtered, h1_random_error, layers_from_static, welch_h1, welch_segments


def test_a_record_filtered_by_a_column_gives_back_its_transfer_function():
    """White noise through the continuum column, then Welch's H1: the column's |H| where the bins
    resolve it (away from the sharp peak)."""
    rng = np.random.default_rng(3)
    t = np.arange(20000) * 1e-3
    base = rng.standard_normal(t.size)
    layers = [(0.4, 130.0, 0.05, 1500.0)]
    surface = filtered(t, base, lambda f: continuum_transfer(f, layers))
    f, h1 = welch_h1(t, surface, base, 1024)
    use = (f > 5) & (f < 400)
    np.testing.assert_allclose(h1[use], np.abs(continuum_transfer(f[use], layers)), rtol=0.05)


def test_the_h1_error_falls_with_coherence_and_averages():
    assert h1_random_error(1.0, 10) == 0.0
    assert h1_random_error(0.5, 8) == pytest.approx(np.sqrt(0.5) / (np.sqrt(0.5) * 4.0))
    assert h1_random_error(0.9, 40) < h1_random_error(0.9, 10) < h1_random_error(0.5, 10)
    assert welch_segments(8000, 1024) == 14  # half-overlapping: 1 + (8000 - 1024) // 512


def test_the_static_intervals_become_pystratas_layers_top_first_up_to_the_free_surface():
    intervals = [
        {"bottom_m": 0.0, "top_m": 0.1, "v_s_m_s": 150.0},
        {"bottom_m": 0.1, "top_m": 0.25, "v_s_m_s": 120.0},
    ]
    layers = layers_from_static(intervals, 0.3, 1500.0, 0.01)
    assert layers == [(pytest.approx(0.2), 120.0, 0.01, 1500.0), (0.1, 150.0, 0.01, 1500.0)]
