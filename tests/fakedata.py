"""The smallest data files each schema accepts (uwm.schemas), for tests that need a valid file."""
from __future__ import annotations

import copy

SEEDS = [42, 123]


def minimal(name: str, seeds=SEEDS, profile: str = "smoke") -> dict:
    """A schema-valid, seed-consistent `name.json` payload with one group per row list."""
    s = list(seeds)
    per = {
        "theorem": {"seeds": [0], "config": {}, "summary": [], "orbit": {},
                    "rows": [{"d": 2, "pair": 0, "seed": 0, "abs_err": 0.0, "gap": 0.0}]},
        "invariants": {"config": {}, "steps": [0, 1],
                       "rows": [{"seed": x, "dtype": "complex64", "max_spectrum_drift": 0.0,
                                 "max_purity_drift": 0.0} for x in s]},
        "collapse": {"config": {}, "rule": "collapsed when probe R² < 0.05",
                     "rows": [{"model": "uwm", "seed": x, "probe_r2": 0.5, "effective_rank": 3.0} for x in s],
                     "sweep": [{"regulariser": "ema_only", "seed": x, "probe_r2": 0.5, "effective_rank": 3.0}
                               for x in s]},
        "context_probe": {"config": {}, "welch": {},
                          "rows": [{"model": "uwm", "seed": x, "probe_r2": 0.5} for x in s]},
        "blind_rollout": {"config": {}, "horizons": [1], "retrieval_horizons": [1],
                          "rows": [{"model": "uwm", "seed": x, "delta_r2": {"1": 0.1}, "blind_r2": {"1": 0.5},
                                    "teacher_r2": {"1": 0.6}} for x in s]},
        "action_binding": {"config": {}, "battery": [], "task": {},
                           "rows": [{"model": "uwm", "protocol": "counterfactual", "seed": x, "h1_h0_ratio": 1.0}
                                    for x in s],
                           "indicator": [{"model": "uwm_cf", "seed": x, "conditions": {"correct": {"accuracy": 0.7}}}
                                         for x in s]},
        "ablations": {"config": {},
                      "rows": [{"hidden": 12, "lr": 3e-4, "seed": x, "conditions": {"correct": {"accuracy": 0.5}}}
                               for x in s],
                      "supervised": [{"hidden": 12, "seed": x, "correct": 0.9, "wrong": 0.8} for x in s],
                      "full_state": [{"model": "uwm_cf", "seed": x, "blind_mean_r2": 0.2,
                                      "blind_velocity_sign_accuracy": 0.7} for x in s]},
        "lstm_tuning": {"config": {}, "validation_seeds": s, "reporting_seeds": s,
                        "trials": [{"number": 0, "state": "COMPLETE", "params": {}, "value": 0.5, "recipe": {},
                                    "per_seed": [{"seed": x, "probe_r2": 0.5} for x in s]}],
                        "rows": [{"trial": 0, "seed": x, "probe_r2": 0.5} for x in s],
                        "chosen": {"protocol": "authors", "trial": 0, "overrides": {}, "objective": 0.5,
                                   "authors_objective": 0.5}},
        "protocol_validation": {"config": {}, "validation_seeds": s, "scores": {"none": 0.5},
                                "rows": [{"filter_tying": "none", "seed": x, "probe_r2": 0.5} for x in s],
                                "chosen": {"filter_tying": "none", "score": 0.5}},
        "multiverse": {"config": {}, "default": {}, "universes": []},
        "predictors": {"config": {}, "models": ["lie"],
                       "rows": [{"model": "lie", "seed": x, "parameters": 2048, "delta_r2": {"1": 0.1},
                                 "teacher_r2": {"1": 0.6}, "blind_r2": {"1": 0.5}, "retrieval": {"1": 0.2}}
                                for x in s],
                       "indicator": [{"model": "lie", "seed": x, "parameters": 2048,
                                      "conditions": {"correct": {"accuracy": 0.7}}} for x in s]},
        "belief": {"config": {}, "posterior": {"0": {"coverage_90": {"all": 0.9}, "mean_std_v": 0.1}},
                   "rows": [{"model": "uwm", "seed": x, "mean_v_r2": {"0": 0.9}, "std_v_r2": {"0": 0.5},
                             "coverage": {"0": {"all": 0.9}}} for x in s]},
    }[name]
    out = {"experiment": name, "profile": profile, "seeds": s,
           "provenance": {"git_commit": "unknown", "profile": profile, "seeds": s}}
    out.update(copy.deepcopy(per))
    return out
