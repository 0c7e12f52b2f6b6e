"""Small mechanics shared by the cores."""

import math


def springs_in_series(k_a: float, k_b: float) -> float:
    """Stiffness of two springs in series, k_a k_b / (k_a + k_b) [N/m]; an infinite spring
    leaves the other unchanged, a zero one gives zero."""
    if math.isinf(k_a):
        return k_b
    if math.isinf(k_b):
        return k_a
    s = k_a + k_b
    return 0.0 if s == 0.0 else k_a * k_b / s
