import math

import numpy as np
import pytest

from uwm import numbers, plots, prose
from uwm.audit import rules


@pytest.mark.parametrize("x, expected", [
    (0.9012, "0.901"), (0.0082, "0.0082"), (42.576, "42.6"), (5.882, "5.88"), (1667.265, "1667"),
    (-6928305899318866118007276631448616960.0, "-6.9e+36"), (4.1e4, "4.1e+04"), (9999.4, "9999"),
    (2.4e-7, "2.4e-07"), (0.0, "0.000"), (None, "—"), (math.nan, "—"), (math.inf, "—"), ("x", "—"),
])
def test_one_rule(x, expected):
    assert numbers.fmt(x) == expected


def test_no_number_prints_more_than_five_digits():
    for e in range(-40, 40):
        for m in (1.0, 1.23456789, 9.87654321):
            for sign in (1, -1):
                digits = sum(c.isdigit() for c in numbers.fmt(sign * m * 10.0 ** e).split("e")[0])
                assert digits <= 5, (m, e)


def test_single_value_has_no_std_everywhere():
    # One seed has no spread: every helper says so the same way (std None, no "±").
    assert numbers.mean_std([0.5]) == (0.5, None)
    assert plots.mean_std([0.5]) == (0.5, None)
    assert rules.mean_std([0.5]) == (0.5, None)
    assert numbers.pm([0.5]) == "0.500"
    assert plots.pm_cell([0.5]) == prose.pm([0.5]) == rules.pm([0.5]) == "0.500"
    assert numbers.fmt_pm(0.5, None) == "0.500"


def test_mean_std_over_seeds_ddof_1_and_drops_missing():
    m, s = numbers.mean_std([1.0, 2.0, None, math.nan, 3.0])
    assert m == 2.0 and s == pytest.approx(np.std([1, 2, 3], ddof=1))
    assert numbers.mean_std([]) == (pytest.approx(math.nan, nan_ok=True), None)
    assert numbers.pm([]) == "—"


def test_tables_prose_and_audit_agree():
    vals = [-6.9e36, -1.2e37, -1.5e36]
    assert prose.pm(vals) == rules.pm(vals) == "-6.8e+36 ± 5.3e+36"
    # a table cell is the same text, then the 95 % bootstrap interval of the mean (#14)
    assert plots.pm_cell(vals).startswith("-6.8e+36 ± 5.3e+36 [")


def test_audit_keeps_a_diverged_seed():
    # A table skips a missing metric; the audit must not drop an infinite (diverged) seed.
    vals = [0.1, float("-inf"), 0.3]
    assert numbers.mean_std(vals)[0] == pytest.approx(0.2)
    assert rules.mean_std(vals)[0] == float("-inf")
    assert math.isnan(rules.mean_std([0.1, math.nan])[0])


@pytest.mark.parametrize("args, expected", [
    ((0.9012, 0.0321), "0.901 ± 0.032"),
    ((0.9012, 0.0321, 2), "0.90 ± 0.03"),
    ((-0.0421, 0.0862), "-0.042 ± 0.086"),
    ((-0.0001, 0.0), "-1.0e-04 ± 0.000"),  # below 1e-3: scientific, not rounded to zero
    ((-0.004, 0.0, 1), "0.00 ± 0.0"),  # no "-0.00"
    ((0.77, None), "0.770"),
])
def test_fmt_pm(args, expected):
    assert numbers.fmt_pm(*args) == expected


def test_fmt_pm_numpy_scalars():
    np = pytest.importorskip("numpy")
    assert numbers.fmt_pm(np.float32(0.5), np.float64(0.25), 2) == "0.50 ± 0.25"


def test_missing_value_policies():
    """One helper, three named policies: skip (prose), keep (audit), refuse (figures, tables)."""
    assert list(numbers.values([1.0, None, math.inf, 3.0], "skip")) == [1.0, 3.0]
    kept = numbers.values([1.0, None, math.inf], "keep")
    assert kept[0] == 1.0 and math.isnan(kept[1]) and math.isinf(kept[2])
    assert numbers.values([None, None], "refuse").size == 0  # absent from every row: "—", not an error
    with pytest.raises(ValueError, match="value 2 of 3 is missing: refusing to drop it"):
        numbers.values([1.0, None, 3.0], "refuse")
    with pytest.raises(ValueError, match="not finite"):
        numbers.values([1.0, math.nan], "refuse")
    with pytest.raises(TypeError, match="expected a number"):
        numbers.values([1.0, "0.5"], "refuse")
    with pytest.raises(ValueError, match="missing must be one of"):
        numbers.values([1.0], "drop")


def test_pm_interval_and_empty_text():
    assert numbers.pm([0.1, 0.2, 0.3], interval=True).startswith("0.200 ± 0.100 [")
    assert "[" not in numbers.pm([0.5], interval=True)  # no interval from one value
    assert numbers.pm([], empty="n/a") == "n/a" and numbers.pm([None], missing="refuse") == "—"
    assert numbers.pm([0.1, math.inf], missing="keep") == "— ± —"  # a diverged seed shows, never vanishes

