"""Experiment `multiverse`: the claims' experiments under every reading of the open choices.

A *universe* (`uwm.protocols.Universe`) is one value on each axis the paper leaves open. The
default universe is the package's reading; `universes` adds each other value of every axis,
one at a time, and the full product of the two training axes that interact (observation phase
× filter tying). In each, experiments 03–05 (the context probe, the blind rollout, action
binding) are computed again on the paper's three seeds, with their single-seed
protocol rows left out; the audit then applies every claim's unchanged rule to each universe
(`holds_in` in figures/claims.json) and notebook 07 draws the specification curves.

The default universe itself is not recomputed: it is the committed data restricted to the
paper's seeds.
"""
from __future__ import annotations

import itertools
import logging
from dataclasses import replace

from ... import experiments as ex
from ... import protocols
from ...profiles import PAPER_SEEDS_3

log = logging.getLogger(__name__)

REQUIRED = ("universes", "default", "seeds")
EXPERIMENTS = ("context_probe", "blind_rollout", "action_binding")
"""What each universe recomputes: the experiments behind the mapped claims. The ablations (06:
Table S2's hidden 255, the supervised control at batch 64) are not: they cost more than the
rest of the multiverse together on two cores, so their claims stay unmapped."""


OWN_EXPERIMENT = ("regime",)
"""Axes whose other value another experiment computes: `regime=calibrated` needs the regime
search's result and is mapped on the ten reporting seeds by `uwm.experiments.regime`, which
records it as a universe of its own (the audit reads both files)."""


def universes(default: protocols.Universe) -> list[protocols.Universe]:
    """Every other value of each axis from the default, then phase × tying in full."""
    out = []
    base = replace(default, protocol_rows=False)
    for axis, values in protocols.AXES.items():
        if axis in OWN_EXPERIMENT:
            continue
        for v in values:
            if v != getattr(default, axis):
                out.append(replace(base, **{axis: v}))
    for phase, tying in itertools.product(protocols.AXES["obs_phase"], protocols.AXES["filter_tying"]):
        u = replace(base, obs_phase=phase, filter_tying=tying)
        if u.differs(default).keys() == {"obs_phase", "filter_tying"}:
            out.append(u)
    return list(dict.fromkeys(out))


SMOKE_UNIVERSES = 2
"""The smoke profile maps only the first universes: it proves the code runs, nothing more."""
SMOKE_SEEDS = 1
"""... and on the first seed only (each universe trains notebooks 03–05 again)."""


def default_seeds(prof) -> list:
    return list(PAPER_SEEDS_3 if prof.name == "paper" else PAPER_SEEDS_3[:SMOKE_SEEDS])


def worlds(prof, universe) -> list[protocols.Universe]:
    """The universes mapped. Each is `universe` (the resolved default) with other choices, so it
    carries what the tuned recipe means whichever vector protocol the default has."""
    out = universes(universe)
    return out[:SMOKE_UNIVERSES] if prof.name == "smoke" else out


def _plans(prof, seeds, worlds) -> list:
    return list(dict.fromkeys(c for u in worlds for name in EXPERIMENTS
                              for c in ex.REGISTRY[name].load_module().configs(prof, seeds, u)))


def configs(prof, seeds, universe) -> list:
    """Every universe's runs of the mapped experiments."""
    return _plans(prof, list(seeds or default_seeds(prof)), worlds(prof, universe))


def parts(prof, seeds, universe) -> list[int]:
    """The universes, by index in `worlds`: each is computed on its own (`compute_part`), so
    `evaluate_all` spreads them over its processes."""
    return list(range(len(worlds(prof, universe))))


def compute_part(prof, seeds, universe, runner, data_dir, part: int) -> dict:
    """Universe `part` of `worlds`: experiments 03–05 computed again in it."""
    seeds = list(seeds or default_seeds(prof))
    u = worlds(prof, universe)[part]
    log.info("multiverse: universe %d of %d: %s", part + 1, len(worlds(prof, universe)), u.label(universe))
    data = {name: ex.REGISTRY[name].load_module().compute(prof, seeds, u, runner, data_dir)
            for name in EXPERIMENTS}
    return {"label": u.label(universe), "choices": u.choices(), "differs": u.differs(universe), "data": data}


def compute(prof, seeds, universe, runner, data_dir, *, done: dict | None = None) -> dict:
    """Every universe; `done` holds those already computed (`compute_part`, by index)."""
    done = done or {}
    seeds = list(seeds or default_seeds(prof))
    default = universe
    mapped = worlds(prof, default)
    todo = [i for i in range(len(mapped)) if i not in done]
    if todo:  # one call for every universe's runs left: the planner stacks what it can
        runner.train_many(_plans(prof, seeds, [mapped[i] for i in todo]))
    out = [done[i] if i in done else compute_part(prof, seeds, default, runner, data_dir, i)
           for i in range(len(mapped))]
    return {"config": {"axes": {k: list(v) for k, v in protocols.AXES.items()},
                       "rules": protocols.DEFAULT_RULES, "experiments": list(EXPERIMENTS),
                       "design": "each other value of every axis, one at a time from the default; "
                                 "observation phase × filter tying in full"},
            "seeds": seeds, "default": default.choices(), "universes": out}
