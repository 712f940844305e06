"""The vocabulary of our own claims (docs/protocol.md §10): claims the paper does not make,
judged by rules fixed before their runs, on paired bootstrap intervals over seeds.

Our claims use the audit's verdict constants internally (REPRODUCED is shown as "holds",
NOT_REPRODUCED as "does not hold"; `OURS_WORDS`), so every piece of the audit's machinery,
seed subsets included, applies to them unchanged."""
from __future__ import annotations

from .. import numbers
from .. import stats as ustats
from .rules import NOT_REPRODUCED, PARTLY, REPRODUCED, Data, Finding, Missing, finite_value

OURS_NOTE = "ours: the paper does not test this (docs/protocol.md §10)"
"""The `paper` cell of every one of our claims."""
OURS_WORDS = {REPRODUCED: "holds", PARTLY: "partly", NOT_REPRODUCED: "does not hold"}
"""How a verdict of one of our claims reads."""


def by_seed(rows: list[dict], model: str, get, what: str) -> dict:
    """{seed: value} of `model`'s rows; a missing or non-finite value raises (never dropped)."""
    out = {}
    for r in rows:
        if r.get("model") == model:
            out[r.get("seed")] = finite_value(get(r), f"{what} of {model} seed {r.get('seed')}")
    if not out:
        raise Missing(f"no rows of {model} for {what}")
    return out


def paired(a: dict, b: dict, what: str) -> dict:
    """The 95 % bootstrap interval of the mean per-seed difference a − b (seeds both have)."""
    seeds = sorted(set(a) & set(b))
    if len(seeds) < 2:
        raise Missing(f"{what}: fewer than two seeds in common")
    iv = ustats.interval([a[s] - b[s] for s in seeds])
    return {**iv, "seeds": seeds}


def seed_interval(values: dict) -> dict:
    """The 95 % bootstrap interval of the mean of {seed: value}, with the seeds it used."""
    if len(values) < 2:
        raise Missing("fewer than two seeds")
    return {**ustats.interval(list(values.values())), "seeds": sorted(values)}


ENTROPY_BOUND = 0.3
"""The entropy-tracking claims (ours-belief-entropy, ours-ring-entropy): the lower end of the
Spearman interval a clear positive rank correlation needs."""


def entropy_tracking(iv: dict):
    """The entropy-tracking rule on a Spearman interval over seeds: holds when its lower end is
    above `ENTROPY_BOUND`; does not hold when it contains 0 or lies below it; partly otherwise."""
    verdict = REPRODUCED if iv["low"] > ENTROPY_BOUND else NOT_REPRODUCED if iv["low"] <= 0 else PARTLY
    reason = {REPRODUCED: "a clear positive rank correlation", NOT_REPRODUCED: "no positive rank correlation",
              PARTLY: "positive but weak"}[verdict]
    return Finding(verdict, f"Spearman S(ρ_S) vs posterior entropy: {text(iv)}", reason, {"spearman": iv},
                   iv["seeds"])


def side(iv: dict) -> str:
    """Where an interval lies against 0: above, below or contains."""
    if iv["low"] is None:
        raise Missing("no interval (a single value)")
    return "above" if iv["low"] > 0 else "below" if iv["high"] < 0 else "contains"


def text(iv: dict) -> str:
    """An interval as text: "mean [low, high]"."""
    return f"{numbers.fmt(iv['mean'])} {ustats.format_interval(iv, numbers.fmt)}"


def cond_acc(D: Data, name: str, model: str, condition: str) -> dict:
    """{seed: indicator accuracy} of `model` under `condition` in file `name`."""
    rows = D.rows(name, "indicator")
    return by_seed(rows, model, lambda r: (r.get("conditions") or {}).get(condition, {}).get("accuracy"),
                   f"{name}.json indicator accuracy ({condition})")
