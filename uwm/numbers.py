"""One mean ± std and one way to print a number, for tables, prose and the audit alike.

The rule (`fmt`): numbers below 1 keep `digits` decimals as the paper writes them (0.901), one
more below 0.01 so two significant figures survive (0.0082); numbers from 1 up keep at most
three significant figures without rounding away integer digits (42.6, 1667); past 1e4 and
below 1e-3 the notation is scientific with two significant figures (4.1e+04, 2.4e-07), so a
blind R² of −6.9 × 10³⁶ prints as "-6.9e+36", not as 37 digits.
"""
from __future__ import annotations

import math

import numpy as np

MISSING = "—"
SCI_ABOVE = 1e4
SCI_BELOW = 1e-3


def _float(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def finite(values) -> np.ndarray:
    """The finite values of `values` as floats (None, nan, inf and non-numbers dropped)."""
    v = np.asarray([_float(x) for x in values], float)
    return v[np.isfinite(v)]


def mean_std(values, skip_missing: bool = True) -> tuple[float, float | None]:
    """Mean and sample std (ddof = 1, the paper's ± over seeds).

    skip_missing: over the finite values only (tables and figures: a missing metric is "—");
    False: over every value, so a nan or an infinite seed makes the mean nan or infinite (the
    audit: a diverged seed must not vanish from a verdict). (nan, None) when there is no value;
    std None for a single value: one seed has no spread, and "± 0.000" would claim one."""
    v = finite(values) if skip_missing else np.asarray([_float(x) for x in values], float)
    if v.size == 0:
        return math.nan, None
    with np.errstate(invalid="ignore"):  # inf − inf in the std of an infinite seed: nan, said by the mean
        return float(v.mean()), (float(v.std(ddof=1)) if v.size > 1 else None)


def fmt(x, digits: int = 3) -> str:
    """`x` as text by the module's rule; "—" when it is missing or not finite."""
    x = _float(x)
    if not math.isfinite(x):
        return MISSING
    a = abs(x)
    if a == 0:
        return f"{0:.{digits}f}"
    if a >= SCI_ABOVE or a < SCI_BELOW:
        return f"{x:.1e}"
    if a >= 1:
        decimals = min(digits, max(0, 2 - math.floor(math.log10(a))))
    else:
        decimals = digits + (1 if a < 0.01 else 0)
    s = f"{x:.{decimals}f}"
    return s[1:] if s.startswith("-") and float(s) == 0 else s  # no "-0.000"


def fmt_pm(mean, std=None, digits: int = 3) -> str:
    """"0.901 ± 0.032"; the mean alone when `std` is None (a single value)."""
    if std is None:
        return fmt(mean, digits)
    return f"{fmt(mean, digits)} ± {fmt(std, digits)}"


def pm(values, digits: int = 3) -> str:
    """Mean ± std of per-seed `values` by the rule; "—" when none is finite."""
    m, s = mean_std(values)
    return MISSING if math.isnan(m) else fmt_pm(m, s, digits)
