"""Richardson extrapolation of an accuracy ladder against ladders with a known limit."""

import math

import pytest

from master.studies.accuracy import richardson_reference


@pytest.mark.parametrize(("c", "p"), [(0.1, 2.0), (-0.3, 2.0), (0.05, 1.0), (2.0, 3.0)])
def test_richardson_recovers_the_limit_of_a_power_law_ladder(c, p):
    # q(v) = 1 + c v^p exactly, v halved along the ladder (coarse -> fine): the extrapolated
    # value is the limit 1 and the observed order is p, to round-off.
    values = [4.0, 2.0, 1.0]
    runs = [{"q": {"x": 1.0 + c * v**p}} for v in values]
    ref, order = richardson_reference(values, runs, "x")
    assert order == pytest.approx(p, rel=1e-12)
    assert ref == pytest.approx(1.0, abs=1e-12)


def test_the_review_ladder_extrapolates_to_one():
    # The ladder of the review: 1 + 0.1 v^2 at v = 4, 2, 1 (the old sign put it above q3 = 1.1).
    runs = [{"q": {"x": 1.0 + 0.1 * v**2}} for v in (4.0, 2.0, 1.0)]
    ref, _ = richardson_reference([4.0, 2.0, 1.0], runs, "x")
    assert math.isclose(ref, 1.0, abs_tol=1e-12)


def test_no_clean_order_falls_back_to_the_finest_run():
    # Oscillating differences (d1 / d2 < 0): no order, the finest value is the reference.
    runs = [{"q": {"x": v}} for v in (1.0, 1.2, 1.1)]
    assert richardson_reference([4.0, 2.0, 1.0], runs, "x") == (1.1, None)
