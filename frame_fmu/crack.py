"""Fracture-mechanics crack spring (paper eqs 8-12).

An axial crack of depth ``a`` in a section of depth ``h`` acts as a spring in
series with the element that holds it (Rizos et al. 1990; Tada et al. 2000):

    k_x = E A / ((1 - poisson^2) * 2 pi h f(a/h))                     (8)
    f(r) = 0.627 r^2 - 0.172 r^3 + 5.921 r^4 - 10.700 r^5 + 31.564 r^6
           - 67.445 r^7 + 139.048 r^8 - 146.577 r^9 + 92.306 r^10    (9)
    k^D  = k k_x / (k + k_x) = k alpha / (alpha + 1),  alpha = k_x / k  (10-12)

``poisson`` is Poisson's ratio (the paper's mu in eq 8, not a friction
coefficient). k_x does not depend on the element length, so alpha does.
f(0) = 0, so a/h = 0 gives k_x = inf and k^D = k exactly (no division by zero).
"""

import math

from sandframe_common.errors import require, require_positive
from sandframe_common.mechanics import springs_in_series

# Coefficients of eq (9), for powers 2..10 of the crack depth ratio.
_F_COEFFS = (0.627, -0.172, 5.921, -10.700, 31.564, -67.445, 139.048, -146.577, 92.306)


def check_depth_ratio(name: str, depth_ratio: float) -> None:
    """Refuse a crack depth ratio outside 0 <= a/h < 1, naming ``name``."""
    require(name, depth_ratio, "0 <= a/h < 1", 0.0 <= float(depth_ratio) < 1.0)


def compliance_function(depth_ratio: float) -> float:
    """f(a/h) of eq (9), dimensionless; valid for 0 <= a/h < 1."""
    check_depth_ratio("crack_depth_ratio", depth_ratio)
    r = float(depth_ratio)
    return sum(c * r ** (p + 2) for p, c in enumerate(_F_COEFFS))


def crack_spring_stiffness(
    youngs_modulus_pa: float, area_m2: float, section_depth_m: float, poisson: float, depth_ratio: float
) -> float:
    """Crack spring stiffness k_x [N/m] of eq (8); ``inf`` for an intact section (a/h = 0)."""
    require_positive("youngs_modulus_pa", youngs_modulus_pa)
    require_positive("area_m2", area_m2)
    require_positive("section_depth_m", section_depth_m)
    require("poisson", poisson, "0 <= poisson < 0.5", 0.0 <= poisson < 0.5)
    f = compliance_function(depth_ratio)
    if f == 0.0:
        return math.inf
    return youngs_modulus_pa * area_m2 / ((1.0 - poisson**2) * 2.0 * math.pi * section_depth_m * f)


def series_stiffness(k_element: float, k_crack: float) -> float:
    """Element in series with a crack spring, eq (10); k_crack = inf returns k_element."""
    return springs_in_series(k_element, k_crack)
