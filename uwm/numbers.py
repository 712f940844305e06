"""One mean ± std and one way to print a number, for tables, prose and the audit alike.

`mean_std` and `pm` are the only mean ± std helpers of the package; figures, tables, prose and
the audit differ only in what they do with a missing value, a named policy (`MISSING_VALUES`).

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


MISSING_VALUES = ("skip", "keep", "refuse")
"""What `values` does with a missing or non-finite value, one policy per reader:

- skip: drop it (prose, and tables where a metric is simply absent: "—");
- keep: keep it, so a nan or an infinite seed makes the mean nan or infinite (the audit: a
  diverged seed must not vanish from a verdict);
- refuse: [] when the metric is absent from every row, else raise on a value missing from some
  rows only, a non-number or a non-finite number (figures and tables: a mean and its "n seeds"
  are always over every row asked for)."""


def number(x) -> float:
    """A number as float; None (an absent metric) as nan. Anything else raises: a numeric string
    or a boolean in the data is a defect, not a value (uwm.schemas refuses such files)."""
    if x is None:
        return math.nan
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise TypeError(f"expected a number, got {type(x).__name__} {x!r:.40}")
    return float(x)


def values(xs, missing: str = "skip") -> np.ndarray:
    """`xs` as a float array, by the `missing` policy (`MISSING_VALUES`)."""
    if missing == "skip":
        return finite(xs)
    if missing == "keep":
        return np.asarray([_float(x) for x in xs], float)
    if missing != "refuse":
        raise ValueError(f"missing must be one of {', '.join(MISSING_VALUES)}, not {missing!r}")
    xs = list(xs)
    if all(x is None for x in xs):
        return np.zeros(0)
    v = np.asarray([number(x) for x in xs], float)
    if not np.isfinite(v).all():
        i = int(np.flatnonzero(~np.isfinite(v))[0])
        what = "missing" if xs[i] is None else f"not finite ({xs[i]})"
        raise ValueError(f"value {i + 1} of {len(xs)} is {what}: refusing to drop it")
    return v


def mean_std(xs, missing: str = "skip") -> tuple[float, float | None]:
    """Mean and sample std (ddof = 1, the paper's ± over seeds) of `values(xs, missing)`.

    (nan, None) when there is no value; std None for a single value: one seed has no spread,
    and "± 0.000" would claim one."""
    v = values(xs, missing)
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


def pm(xs, digits: int = 3, missing: str = "skip", interval: bool = False, empty: str = MISSING) -> str:
    """Mean ± std of per-seed `xs` by the rule (`values(xs, missing)`); `empty` when there is no
    value. interval: then the 95 % bootstrap interval of the mean in brackets (`uwm.stats`; none
    below two values), as table cells show it."""
    v = values(xs, missing)
    if not v.size:
        return empty
    text = fmt_pm(*mean_std(v, "keep"), digits)
    if interval:
        from . import stats  # scipy; only tables need it

        ci = stats.format_interval(stats.interval(v), lambda x: fmt(x, digits))
        text += f" {ci}" if ci else ""
    return text
