"""Experiment `protocol_validation`: the default filter tying, chosen on the validation seeds.

The paper calls the belief filter's between-observation step a unitary conjugation and a
"prediction step" without saying whether it is the predictor's own U(a). Which reading is the
package's default is decided here, by the rule in `protocols.DEFAULT_RULES["filter_tying"]`,
fixed before any run: the collapse dashboard's held-out probe R² of the UWM-JEPA context latent
(teacher target, the dashboard's run), mean over the validation seeds, a collapsed seed counting
0; a tied reading replaces the untied one only if it is higher by more than
`protocols.FILTER_TYING_MARGIN`. Validation seeds are disjoint from every reporting seed, and
the criterion never looks at a paper number. The observation phase is not chosen by a score
(`DEFAULT_RULES["obs_phase"]`): both phases are mapped by the multiverse.
"""
from __future__ import annotations

from dataclasses import replace

from ... import experiments as ex
from ... import protocols
from ...profiles import REPORTING_SEEDS, VALIDATION_SEEDS
from ..collapse import compute as collapse

REQUIRED = ("rows", "chosen", "validation_seeds")
TYINGS = protocols.AXES["filter_tying"]


def universes(universe: protocols.Universe) -> dict:
    """The readings compared: `universe` (the text's, as the command hands it) with each tying."""
    return {tying: replace(universe, filter_tying=tying) for tying in TYINGS}


def by_tying(prof, seeds, universe) -> dict:
    seeds = list(seeds or VALIDATION_SEEDS)
    return {tying: [ex.base_config(prof, u, model="uwm", seed=s, **collapse.DEFAULT) for s in seeds]
            for tying, u in universes(universe).items()}


def configs(prof, seeds, universe) -> list:
    return [c for cs in by_tying(prof, seeds, universe).values() for c in cs]


def all_configs(prof, data: dict, universe) -> list:
    return configs(prof, data["validation_seeds"], universe)


def compute(prof, seeds, universe, runner, data_dir) -> dict:
    seeds = list(seeds or VALIDATION_SEEDS)
    if set(seeds) & set(REPORTING_SEEDS):
        raise ValueError("validation must run on validation seeds, disjoint from the reporting seeds")
    cfgs = by_tying(prof, seeds, universe)
    flat = configs(prof, seeds, universe)
    runs = dict(zip(flat, runner.train_many(flat)))
    rows, score = [], {}
    for tying, cs in cfgs.items():
        u = universes(universe)[tying]  # the universe's probes
        for cfg in cs:
            model, rec = runs[cfg]
            rows.append({"filter_tying": tying, "seed": cfg.seed, "final_loss": rec["final_loss"],
                         "parameters": rec["parameters"]["total"],
                         **collapse.diagnose(model, cfg.env, prof, u)})
        mine = [r for r in rows if r["filter_tying"] == tying]
        score[tying] = sum(0.0 if r["collapsed"] else r["probe_r2"] for r in mine) / len(mine)
    best = max(TYINGS, key=lambda t: score[t])
    chosen = best if score[best] > score["none"] + protocols.FILTER_TYING_MARGIN else "none"
    return {"config": {"rule": protocols.DEFAULT_RULES["filter_tying"],
                       "margin": protocols.FILTER_TYING_MARGIN, "train": cfgs["none"][0].to_dict(),
                       "n_train": prof.n_train, "n_eval": prof.n_eval},
            "seeds": seeds, "validation_seeds": seeds, "rows": rows,
            "scores": score, "chosen": {"filter_tying": chosen, "score": score[chosen]}}
