"""Experiment 05: action binding (Fig. 2, Tables 1–2).

(a) ‖H1‖/‖H0‖ at the end of training, teacher-forced vs counterfactual targets, 3 seeds each,
    both trained and measured here, with the ratio's curve over training and its
    initialisation; extra teacher-forced protocol variants that could explain the paper's 0.03
    (`TEACHER_VARIANTS`).
(b) The action-control battery on UWM-JEPA-CF: HS distance of the final predicted state to
    the correct counterfactual target under correct, reversed, base (H1 = 0), wrong,
    shuffled (across the batch, and in time) and negated actions; the commutator ratio.
(c) The hidden-velocity indicator, UWM-CF vs the 6262-parameter LSTM-JEPA-CF: readout fitted
    on target-encoder latents (1000), applied to blind rollouts (500) per action condition,
    with class counts, majority accuracy, predicted-class counts, margins and the distance
    between predicted and target latents.

Task diagnostics (SPEC §8): the simulator-oracle share of labels each perturbation flips, the
label balance, and how well the last observed token alone predicts the label.
"""
from __future__ import annotations

from dataclasses import replace

from . import evaluate
from . import experiments as ex
from . import probes

REQUIRED = ("rows", "config", "indicator", "battery", "task")
CONDITIONS = ("correct", "none", "shuffled_batch", "shuffled_time", "wrong")
BATTERY = ("correct", "reversed", "base", "wrong", "shuffled_batch", "shuffled_time", "negated")
TEACHER_VARIANTS = {
    "teacher": {},
    "teacher_small_h1": {"uwm": {"h1_init_scale": 0.003}, "weight_decay": 1e-3},
}
"""Teacher-forced protocols: the faithful one, and one with a tiny H1 initialisation and
stronger weight decay (does the paper's 0.03 come from the initialisation, not the target?)."""


def _uwm(prof, target, seed, overrides=None):
    cfg = ex.base_config(prof, model="uwm", target=target, seed=seed)
    overrides = dict(overrides or {})
    if "uwm" in overrides:
        cfg = replace(cfg, uwm=replace(cfg.uwm, **overrides.pop("uwm")))
    return replace(cfg, **overrides)


def configs(prof, seeds):
    cf = [_uwm(prof, "counterfactual", s) for s in seeds]
    teacher = {v: [_uwm(prof, "teacher", s, o) for s in seeds] for v, o in TEACHER_VARIANTS.items()}
    lstm = [ex.base_config(prof, model="lstm", target="counterfactual", seed=s) for s in seeds]
    return cf, teacher, lstm


def compute(profile: str, seeds=None, jobs: int = 1) -> dict:
    prof = ex.get_profile(profile)
    seeds = list(seeds or prof.seeds3)
    cf, teacher, lstm = configs(prof, seeds)
    every = cf + [c for v in teacher.values() for c in v] + lstm
    runs = dict(zip(every, ex.train.train_many(every, jobs)))
    rows = []
    for name, cfgs in [("counterfactual", cf), *teacher.items()]:
        for cfg in cfgs:
            model, rec = runs[cfg]
            rows.append({"model": "uwm", "protocol": name, "seed": cfg.seed,
                         "h1_h0_ratio": rec["h1_h0_ratio"], "ratio_curve": rec["ratio_curve"],
                         "commutator_ratio": rec["commutator_ratio"],
                         "h1_init_scale": cfg.uwm.h1_init_scale, "weight_decay": cfg.weight_decay,
                         "parameters": rec["parameters"]["total"], "final_loss": rec["final_loss"]})
    indicator, battery = [], []
    n_tr, n_ev = prof.n_train, min(prof.n_eval, 500)
    for label, cfgs in (("uwm_cf", cf), ("lstm_cf", lstm), ("uwm_teacher", teacher["teacher"])):
        for cfg in cfgs:
            model, rec = runs[cfg]
            res = evaluate.indicator(model, cfg.env, n_tr, n_ev, seed=cfg.seed, conditions=CONDITIONS)
            Z, _ = evaluate.context_latents(model, cfg.env, prof.n_eval, seed=5, target=True)
            indicator.append({"model": label, "seed": cfg.seed, "parameters": rec["parameters"]["total"],
                              "target_effective_rank": probes.effective_rank(Z), **res})
            if cfg.model == "uwm":
                battery.append({"model": label, "seed": cfg.seed,
                                "commutator_ratio": rec["commutator_ratio"],
                                "hs_distance": evaluate.hs_battery(model, cfg.env, n_ev, cfg.seed, BATTERY)})
    env = cf[0].env
    task = {"oracle_flip_share": evaluate.oracle_flip_shares(env),
            **evaluate.label_diagnostics(env)}
    return {"config": {"counterfactual": cf[0].to_dict(), "lstm": lstm[0].to_dict(),
                       "teacher_variants": TEACHER_VARIANTS, "conditions": list(CONDITIONS),
                       "battery": list(BATTERY), "n_train": n_tr, "n_eval": n_ev,
                       "readout": probes.PROBE_SETTINGS["classification"]},
            "seeds": seeds, "rows": rows, "indicator": indicator, "battery": battery, "task": task}
