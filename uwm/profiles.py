"""Profiles and seed sets: how big a run is and which seeds it uses (the ground floor).

Everything above reads these names from here: the registry, every experiment's compute, the
plots' defaults and the audit's seed subsets. This module imports nothing of the package.
"""
from __future__ import annotations

from dataclasses import dataclass

PAPER_SEEDS_3 = (42, 123, 456)
"""The paper's seeds for its 3-seed experiments (the authors' records)."""
PAPER_SEEDS_5 = (42, 123, 456, 789, 2024)
"""The paper's seeds for the 5-seed context probe."""
REPORTING_SEEDS = PAPER_SEEDS_5 + (1, 2, 3, 4, 5)
"""Every headline experiment (01–06) is reported on these ten seeds: the paper's first, so the
paper-matched tables can show the paper's seeds beside all seeds, then five more, chosen
before any run as the smallest positive integers not already used."""
VALIDATION_SEEDS = (9001, 9002, 9003)
"""Seeds on which open protocol choices are made, disjoint from every reporting seed: a choice
is never made on the numbers it is reported with."""
assert not set(REPORTING_SEEDS) & set(VALIDATION_SEEDS)


@dataclass(frozen=True)
class Profile:
    """How big a run is. `paper` follows the paper's budgets; `smoke` only proves the code runs."""

    name: str
    """paper | smoke"""
    steps: int
    """JEPA optimisation steps (paper: 5000)"""
    supervised_steps: int
    """steps of the supervised control (paper: 3000)"""
    n_train: int
    """probe / readout training examples (paper: 1000)"""
    n_eval: int
    """held-out evaluation examples (paper: 500 for the indicator, 1000 for the context probe)"""
    n_candidates: int
    """retrieval candidates (paper: 500)"""
    seeds: tuple
    """default seeds of every reporting experiment (paper: the ten `REPORTING_SEEDS`, also for
    the experiments the paper ran on 3 or 5 seeds)"""


PROFILES = {
    "paper": Profile("paper", 5000, 3000, 1000, 1000, 500, REPORTING_SEEDS),
    # smoke: only proves the code runs end to end; two seeds, the fewest that give every group
    # of rows a spread and the seed-consistency checks something to compare
    "smoke": Profile("smoke", 12, 12, 80, 60, 50, (42, 123)),
}


def get_profile(name: str | Profile) -> Profile:
    """The profile called `name` (a Profile is returned as it is)."""
    if isinstance(name, Profile):
        return name
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; choose one of {', '.join(PROFILES)}")
    return PROFILES[name]
