"""Ensemble statistics over deposit samples: mean, spread and a confidence interval of the mean.

The interval is Student's t: mean +- t(1 - alpha/2, n - 1) s / sqrt(n), with s the sample
standard deviation (ddof = 1). It is exact for normal samples and a good approximation for the
handful of seeds a study affords when the metric is a peak or an RMS of a long record; a
bootstrap would need many more samples than a study has to be any better. n = 1 has no spread
and no interval (reported as None, never as zero).
"""

import math

import numpy as np
from scipy import stats as _st

from sandframe_common.errors import ConfigError

# How the intervals every table reports are made, in the words the tables record.
T_INTERVAL = "95 % confidence interval of the mean, Student t (master.analysis.stats.mean_ci)"
WELCH_INTERVAL = "Welch's interval of a difference of means (master.analysis.stats)"


def t_half_width(std, n: int, level: float = 0.95):
    """Half-width of the Student-t interval of a mean: t(1 - alpha/2, n - 1) std / sqrt(n).

    ``std`` (ddof = 1) may be an array (a band over time); ``n`` >= 2 samples."""
    return float(_st.t.ppf(0.5 + level / 2.0, n - 1)) * std / math.sqrt(n)


def mean_ci(values, level: float = 0.95) -> dict:
    """{'n', 'mean', 'std', 'ci_low', 'ci_high', 'half_width'} over the finite ``values``."""
    if not 0.0 < level < 1.0:
        raise ConfigError(f"level = {level!r} is not allowed: expected 0 < level < 1")
    x = np.asarray([v for v in values if v is not None], dtype=float)
    x = x[np.isfinite(x)]
    n = int(x.size)
    out = {"n": n, "mean": None, "std": None, "ci_low": None, "ci_high": None, "half_width": None}
    if n == 0:
        return out
    mean = float(x.mean())
    out["mean"] = mean
    if n < 2:
        return out
    std = float(x.std(ddof=1))
    half = t_half_width(std, n, level)
    out.update(std=std, ci_low=mean - half, ci_high=mean + half, half_width=half)
    return out


def difference_ci(a, b, level: float = 0.95) -> dict:
    """CI of mean(b) - mean(a) for independent samples (Welch's t, unequal variances).

    ``resolved`` says whether the interval excludes zero, i.e. whether the sign of the change
    is resolved by the samples at this level."""
    xa = np.asarray([v for v in a if v is not None and np.isfinite(v)], dtype=float)
    xb = np.asarray([v for v in b if v is not None and np.isfinite(v)], dtype=float)
    out = {"difference": None, "ci_low": None, "ci_high": None, "resolved": False}
    if xa.size == 0 or xb.size == 0:
        return out
    d = float(xb.mean() - xa.mean())
    out["difference"] = d
    if xa.size < 2 or xb.size < 2:
        return out
    va, vb = xa.var(ddof=1) / xa.size, xb.var(ddof=1) / xb.size
    se = math.sqrt(va + vb)
    if se == 0.0:
        out.update(ci_low=d, ci_high=d, resolved=d != 0.0)
        return out
    dof = (va + vb) ** 2 / (va**2 / (xa.size - 1) + vb**2 / (xb.size - 1))
    half = float(_st.t.ppf(0.5 + level / 2.0, dof)) * se
    out.update(ci_low=d - half, ci_high=d + half, resolved=bool(d - half > 0.0 or d + half < 0.0))
    return out
