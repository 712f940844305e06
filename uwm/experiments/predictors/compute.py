"""Experiment `predictors` (notebook 08, ours): the predictors the paper names as natural
baselines and never trains, against UWM-JEPA, on the blind-rollout and action-binding tests.

Every vector model here is the LSTM-JEPA of notebooks 04–05 with its three MLPs at width 12
(`action_binding.MATCHED_MLP_HIDDEN`, the matched LSTM-JEPA-CF of notebook 05) and one of five
predictors (`baselines.PREDICTORS`):

- `lstm_matched`: the authors' MLP predictor z' = f(z, a);
- `lie`: z' = exp(A0 + a·A1) z with A0, A1 skew-symmetric: an orthogonal rollout, the vector
  analogue of UWM-JEPA's unitary. If it matches UWM-JEPA, norm preservation and not the
  density matrix is what helps;
- `transformer`: causal attention over z_t and the action tokens;
- `ssm`: a diagonal complex state space (LRU-style), |λ| < 1;
- `ode`: dz/dτ = f(z, a) over one step (torchdiffeq, fixed-step RK4).

All are within 15 % of UWM-JEPA's parameter count (each row records its count). Each is
trained twice, as notebooks 04 and 05 train their models, on the reporting seeds:

- action-free (passive spring, no weight decay): teacher and blind probe R², ΔR² and top-1
  retrieval over horizons (`blind_rollout.evaluate_run`);
- counterfactual targets: the hidden-velocity indicator under every action condition
  (`evaluate.indicator`), and for the Lie predictor ‖A1‖/‖A0‖, the analogue of ‖H1‖/‖H0‖.

UWM-JEPA is trained with the same two protocols, as notebooks 04–05 train it (the same runs,
from the run cache), and again with Corollary S2's orbit-projected target (`uwm_orbit`,
`TrainConfig.target_projection = orbit`), the objective the paper proves removes the unitary
loss floor and never trains with. For it the split of the squared HS distance into the part no
unitary can remove (the spectrum gap) and the rest is recorded beside the claims' numbers.
"""
from __future__ import annotations

import math
from dataclasses import replace

from ... import evaluate, probes
from ... import experiments as ex
from ..action_binding import compute as action_binding
from ..blind_rollout import compute as blind_rollout

REQUIRED = ("rows", "indicator", "config", "models")
VECTOR = {"lstm_matched": "mlp", "lie": "lie", "transformer": "transformer", "ssm": "ssm",
          "ode": "ode"}
"""Model label → `VectorConfig.predictor` of the matched LSTM-JEPA."""
MODELS = ("uwm", "uwm_orbit", *VECTOR)
MLP_HIDDEN = action_binding.MATCHED_MLP_HIDDEN
SMOKE_SEEDS = 1
"""The smoke profile trains its 14 models on the first seed only: it proves the code runs (the
rules' paired intervals are tested on synthetic data, tests/test_audit.py)."""


def default_seeds(prof) -> list:
    return list(prof.seeds if prof.name == "paper" else prof.seeds[:SMOKE_SEEDS])


def _vector(prof, universe, predictor: str, target: str, seed: int):
    extra = {"weight_decay": blind_rollout.PASSIVE_WEIGHT_DECAY} if target == "passive" else {}
    cfg = ex.base_config(prof, universe, model="lstm", target=target, seed=seed, **extra)
    return replace(cfg, vector=replace(cfg.vector, predictor=predictor, mlp_hidden=MLP_HIDDEN))


def _uwm(prof, universe, target: str, seed: int, orbit: bool):
    cfg = (blind_rollout.config(prof, universe, "uwm", seed) if target == "passive"
           else action_binding.uwm_config(prof, universe, "counterfactual", seed))
    return replace(cfg, target_projection="orbit") if orbit else cfg


def by_model(prof, seeds, universe) -> dict:
    """{(model, target): [config per seed]} for target ∈ passive, counterfactual."""
    seeds = list(seeds or default_seeds(prof))
    out = {}
    for target in ("passive", "counterfactual"):
        for m in MODELS:
            out[m, target] = [_uwm(prof, universe, target, s, m == "uwm_orbit") if m.startswith("uwm")
                              else _vector(prof, universe, VECTOR[m], target, s) for s in seeds]
    return out


def configs(prof, seeds, universe) -> list:
    return [c for cfgs in by_model(prof, seeds, universe).values() for c in cfgs]


def compute(prof, seeds, universe, runner, data_dir) -> dict:
    seeds = list(seeds or default_seeds(prof))
    plan = by_model(prof, seeds, universe)
    every = configs(prof, seeds, universe)
    runs = dict(zip(every, runner.train_many(every)))
    rows, indicator = [], []
    n_tr, n_ev = prof.n_train, min(prof.n_eval, 500)
    for (m, target), cfgs in plan.items():
        for cfg in cfgs:
            model, rec = runs[cfg]
            ratio = model.action_ratio()  # NaN for predictors without an action generator
            common = {"model": m, "seed": cfg.seed, "parameters": rec["parameters"]["total"],
                      "final_loss": rec["final_loss"],
                      "action_ratio": ratio if math.isfinite(ratio) else None}
            if target == "passive":
                rows.append({**common, **blind_rollout.evaluate_run(model, cfg.env, prof, universe.probe)})
            else:
                res = evaluate.indicator(model, cfg.env, n_tr, n_ev, seed=cfg.seed,
                                         conditions=action_binding.CONDITIONS, readout=universe.readout)
                indicator.append({**common, **res})
    first = {m: plan[m, "counterfactual"][0] for m in MODELS}
    return {"config": {"models": {m: {"predictor": "unitary" if m.startswith("uwm") else VECTOR[m],
                                      "target_projection": first[m].target_projection,
                                      "mlp_hidden": None if m.startswith("uwm") else MLP_HIDDEN}
                                  for m in MODELS},
                       "passive": plan["lie", "passive"][0].to_dict(),
                       "counterfactual": plan["lie", "counterfactual"][0].to_dict(),
                       "uwm_counterfactual": plan["uwm", "counterfactual"][0].to_dict(),
                       "horizons": list(blind_rollout.HORIZONS),
                       "retrieval_horizons": list(blind_rollout.RETRIEVAL_HORIZONS),
                       "conditions": list(action_binding.CONDITIONS),
                       "n_train": n_tr, "n_eval": n_ev, "n_eval_rollout": prof.n_eval,
                       "n_candidates": prof.n_candidates,
                       "probe": probes.settings(universe)["regression"],
                       "readout": probes.settings(universe)["classification"]},
            "models": list(MODELS), "seeds": seeds, "rows": rows, "indicator": indicator}
