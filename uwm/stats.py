"""Statistics over seeds: bootstrap intervals of a mean, seed subsets, and verdict stability.

**Intervals.** `interval(values)` is the 95 % bootstrap interval of the mean over seeds
(`scipy.stats.bootstrap`, `N_RESAMPLES` resamples, a fixed generator seed so that every run
gives the same digits). The method is recorded with the interval:

- `BCa` (bias-corrected and accelerated) with at least three distinct values;
- `percentile` with two distinct values (BCa's acceleration is a jackknife over the values and
  says nothing with two), or when BCa comes out undefined (not finite);
- `degenerate` when every value is the same (the interval is that value);
- `none` below two values (no interval).

With three seeds any bootstrap interval is close to [min, max] of the three values and covers
the true mean far less often than 95 % (about 75 % for Gaussian draws: the range of three
draws misses the mean with probability 2 · 2⁻³); the nominal rate needs about ten seeds.

**Seed subsets.** `restrict(obj, universe, keep)` drops, from every top-level list of rows of a
data file, the rows whose `seed` is in `universe` but not in `keep`. Rows of other seeds (for
example the theorem check's generator seed) are kept. Single-seed diagnostic rows therefore
leave a subset that does not contain their seed; no audit rule judges them.

**Stability.** `stability(verdict_of, universe, reference)` applies `verdict_of` to seed
subsets of size `SUBSET_SIZE` drawn without replacement from `universe` and returns the share
that equals `reference`. All C(N, k) subsets are enumerated when there are at most
`MAX_ENUMERATE` of them (N = 10 gives 120), otherwise `N_DRAWS` random subsets are drawn with a
fixed generator seed.
"""
from __future__ import annotations

import functools
import itertools
import math
import warnings

import numpy as np
from scipy import stats as _st

CONFIDENCE = 0.95
N_RESAMPLES = 9999
BOOTSTRAP_SEED = 20240
"""Generator seed of every bootstrap: the same data give the same interval on every run."""
SUBSET_SIZE = 3
"""Seeds per resampled subset: the size of the paper's three-seed experiments."""
FRAGILE = 0.9
"""A verdict whose stability is below this is marked fragile."""
MAX_ENUMERATE = 1000
N_DRAWS = 1000
SUBSET_SEED = 20241


def _finite(values) -> np.ndarray:
    a = np.asarray([float(v) for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)], float)
    return a[np.isfinite(a)]


def interval(values, confidence: float = CONFIDENCE) -> dict:
    """{mean, low, high, n, method, confidence}: the bootstrap interval of the mean of the finite
    `values` (see the module docstring for the method); low/high None below two values.

    Memoised on the values themselves (every bootstrap draws from a generator of fixed seed, so
    the same values give the same interval): an audit's stability asks for the intervals of the
    same seed subsets again whenever it is recomputed in one process."""
    a = _finite(values)
    return dict(_interval(tuple(a.tolist()), confidence))


@functools.lru_cache(maxsize=1 << 16)
def _interval(values: tuple, confidence: float) -> dict:
    a = np.asarray(values, float)
    out = {"mean": float(a.mean()) if a.size else None, "low": None, "high": None, "n": int(a.size),
           "method": "none", "confidence": confidence}
    if a.size < 2:
        return out
    distinct = np.unique(a).size
    if distinct == 1:
        return {**out, "low": float(a[0]), "high": float(a[0]), "method": "degenerate"}
    methods = ("BCa", "percentile") if distinct >= 3 else ("percentile",)
    for method in methods:
        with warnings.catch_warnings():  # scipy warns on (near-)degenerate BCa; finiteness is checked below
            warnings.simplefilter("ignore")
            ci = _st.bootstrap((a,), np.mean, n_resamples=N_RESAMPLES, confidence_level=confidence,
                               method=method, vectorized=True, rng=np.random.default_rng(BOOTSTRAP_SEED)
                               ).confidence_interval
        # a resampled mean lies in [min, max]; clipping removes only the rounding of the sums
        low, high = (float(np.clip(x, a.min(), a.max())) for x in (ci.low, ci.high))
        if math.isfinite(low) and math.isfinite(high):
            return {**out, "low": low, "high": high, "method": method}
    return out


def format_interval(iv: dict | None, fmt=lambda x: f"{x:.3g}") -> str:
    """"[low, high]" of an `interval` result; "" when it has none."""
    if not iv or iv.get("low") is None or iv.get("high") is None:
        return ""
    return f"[{fmt(iv['low'])}, {fmt(iv['high'])}]"


# ------------------------------------------------------------------ seed subsets

def file_seeds(obj: dict) -> list:
    """The seeds a data file reports on: its `seeds` list, else the seeds of its `rows`."""
    seeds = obj.get("seeds") if isinstance(obj, dict) else None
    if not isinstance(seeds, list):
        rows = obj.get("rows") if isinstance(obj, dict) else None
        seeds = [r.get("seed") for r in rows if isinstance(r, dict)] if isinstance(rows, list) else []
    return sorted({s for s in seeds if isinstance(s, int) and not isinstance(s, bool)})


def restrict(obj: dict, universe, keep) -> dict:
    """A shallow copy of data file `obj` with the rows of seeds in `universe` but not in `keep`
    left out of every top-level list of rows (and `seeds` cut the same way)."""
    drop = set(universe) - set(keep)
    if not drop or not isinstance(obj, dict):
        return obj
    out = dict(obj)
    for key, value in obj.items():
        if isinstance(value, list) and any(isinstance(r, dict) and "seed" in r for r in value):
            out[key] = [r for r in value if not (isinstance(r, dict) and r.get("seed") in drop)]
    if isinstance(obj.get("seeds"), list):
        out["seeds"] = [s for s in obj["seeds"] if s not in drop]
    return out


def subsets(universe, k: int = SUBSET_SIZE) -> tuple[list[tuple], str]:
    """Seed subsets of size k from `universe` and how they were chosen: every one of the C(N, k)
    when there are at most `MAX_ENUMERATE`, else `N_DRAWS` random draws (fixed seed)."""
    u = sorted(universe)
    if k > len(u) or k < 1:
        return [], "none"
    if math.comb(len(u), k) <= MAX_ENUMERATE:
        return list(itertools.combinations(u, k)), f"all C({len(u)}, {k}) = {math.comb(len(u), k)} subsets"
    rng = np.random.default_rng(SUBSET_SEED)
    draws = [tuple(sorted(u[i] for i in rng.choice(len(u), k, replace=False))) for _ in range(N_DRAWS)]
    return draws, f"{N_DRAWS} random {k}-seed subsets of {len(u)} (generator seed {SUBSET_SEED})"


def stability(verdict_of, universe, reference, k: int = SUBSET_SIZE) -> dict:
    """Share of k-seed subsets of `universe` on which `verdict_of(subset)` equals `reference`.

    Returns {stability, n_subsets, method, counts}; stability None when the universe has fewer
    than k seeds (nothing to resample)."""
    subs, method = subsets(universe, k)
    if not subs:
        return {"stability": None, "n_subsets": 0, "method": method, "counts": {}}
    counts: dict = {}
    for s in subs:
        v = verdict_of(frozenset(s))
        counts[v] = counts.get(v, 0) + 1
    return {"stability": counts.get(reference, 0) / len(subs), "n_subsets": len(subs), "method": method,
            "counts": counts}
