"""Experiment 05: action binding (Fig. 2, Tables 1–2).

(a) ‖H1‖/‖H0‖ at the end of training, teacher-forced vs counterfactual targets, each on the reporting seeds,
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

Task diagnostics (protocol §8): the simulator-oracle share of labels each perturbation flips, the
label balance, and how well the last observed token alone predicts the label.
"""
from __future__ import annotations

from dataclasses import replace

from ... import evaluate
from ... import experiments as ex
from ... import probes
from ...env import ACTIONS

REQUIRED = ("rows", "config", "indicator", "battery", "task")
CONDITIONS = ("correct", "none", "shuffled_batch", "shuffled_time", "wrong")
BATTERY = ("correct", "reversed", "base", "wrong", "shuffled_batch", "shuffled_time", "negated")
TEACHER_VARIANTS = {
    "teacher": {},
    "teacher_small_h1": {"uwm": {"h1_init_scale": 0.0003}, "weight_decay": 1e-3},
    "teacher_online_future": {"online_sees_future": True},
    "teacher_fed_random": {"fed_actions": "random"},
}
"""Teacher-forced protocols (protocol §8: where could the paper's 0.03 come from?): the faithful
one; a tiny H1 initialisation (ratio ≈ 0.03 at step 0) with 100× the weight decay; and one in
which the online encoder also reads the observed future, leaving the predictor nothing to do;
and one whose predictor is fed fresh random actions, unrelated to the future the target
encodes, so that the action term has nothing to bind to."""


def uwm_config(prof, universe, target, seed, overrides=None):
    """A UWM-JEPA run of notebook 05 in `universe`, with a protocol's overrides (its `uwm` key
    goes to `UWMConfig`)."""
    cfg = ex.base_config(prof, universe, model="uwm", target=target, seed=seed)
    overrides = dict(overrides or {})
    if "uwm" in overrides:
        cfg = replace(cfg, uwm=replace(cfg.uwm, **overrides.pop("uwm")))
    return replace(cfg, **overrides)


CF_VARIANTS = {
    "cf_lr3e-4": {"lr": 3e-4},
    "cf_lr1e-3": {"lr": 1e-3},
    "cf_mlp_head": {"uwm": {"head": "mlp"}},
    "cf_large_init": {"uwm": {"h0_init_scale": 0.1, "h1_init_scale": 0.1}},
}
"""Counterfactual protocols we tried on the first seed only, kept as evidence for our choices:
the authors' learning rate, an intermediate one, the paper's projection head g_φ (63→64→12),
and a 10× larger initialisation of the generators."""

MATCHED_MLP_HIDDEN = 12
"""The authors' LSTM-JEPA-CF has 6262 parameters, UWM-JEPA 2048; `lstm_cf_matched` shrinks the
LSTM's three MLPs to width 12 (2258 parameters, +10 % of UWM) for a comparison within 15 %."""


def plan(prof, seeds, universe):
    """The runs, by role; outside the default universe (`protocols.Universe.protocol_rows` off)
    only the faithful teacher protocol and no single-seed rows: the multiverse maps claims, not
    the investigation behind our defaults."""
    seeds = list(seeds or prof.seeds)
    rows = universe.protocol_rows
    cf = [uwm_config(prof, universe, "counterfactual", s) for s in seeds]
    teacher = {v: [uwm_config(prof, universe, "teacher", s, o) for s in seeds]
               for v, o in TEACHER_VARIANTS.items() if rows or v == "teacher"}
    lstm = [ex.base_config(prof, universe, model="lstm", target="counterfactual", seed=s) for s in seeds]
    small = [replace(c, vector=replace(c.vector, mlp_hidden=MATCHED_MLP_HIDDEN)) for c in lstm]
    variants = {v: [uwm_config(prof, universe, "counterfactual", seeds[0], o)] for v, o in CF_VARIANTS.items()
                if rows}
    return cf, {**teacher, **variants}, lstm, small


def configs(prof, seeds, universe) -> list:
    cf, protocols, lstm, small = plan(prof, seeds, universe)
    return cf + [c for v in protocols.values() for c in v] + lstm + small


def ratio_at_init(record: dict) -> float:
    """‖H1‖/‖H0‖ of the untrained model: the first point of the run's ratio curve (0 updates)."""
    step, ratio = record["ratio_curve"][0]
    assert step == 0, "the ratio curve starts at the initialisation"
    return ratio


def compute(prof, seeds, universe, runner, data_dir) -> dict:
    seeds = list(seeds or prof.seeds)
    cf, protocols, lstm, small = plan(prof, seeds, universe)
    every = configs(prof, seeds, universe)
    runs = dict(zip(every, runner.train_many(every)))
    rows = []
    for name, cfgs in [("counterfactual", cf), *protocols.items()]:
        for cfg in cfgs:
            model, rec = runs[cfg]
            rows.append({"model": "uwm", "protocol": name, "seed": cfg.seed,
                         "h1_h0_ratio": rec["h1_h0_ratio"], "ratio_curve": rec["ratio_curve"],
                         "h1_h0_ratio_init": ratio_at_init(rec),
                         "commutator_ratio": rec["commutator_ratio"],
                         "h1_init_scale": cfg.uwm.h1_init_scale, "weight_decay": cfg.weight_decay,
                         "parameters": rec["parameters"]["total"], "final_loss": rec["final_loss"]})
    indicator, battery = [], []
    n_tr, n_ev = prof.n_train, min(prof.n_eval, 500)
    groups = [("uwm_cf", cf), ("lstm_cf", lstm), ("lstm_cf_matched", small)]
    for label, cfgs in groups + [(f"uwm_{v}", c) for v, c in protocols.items()]:
        for cfg in cfgs:
            model, rec = runs[cfg]
            res = evaluate.indicator(model, cfg.env, n_tr, n_ev, seed=cfg.seed, conditions=CONDITIONS,
                                     readout=universe.readout)
            Z, _ = evaluate.context_latents(model, cfg.env, prof.n_eval, seed=5, target=True)
            indicator.append({"model": label, "seed": cfg.seed, "parameters": rec["parameters"]["total"],
                              "target_effective_rank": probes.effective_rank(Z), **res})
            if label in ("uwm_cf", "uwm_teacher"):
                battery.append({"model": label, "seed": cfg.seed,
                                "commutator_ratio": rec["commutator_ratio"],
                                "hs_distance": evaluate.hs_battery(model, cfg.env, n_ev, cfg.seed, BATTERY)})
    env = cf[0].env
    task = {"oracle_flip_share": evaluate.oracle_flip_shares(env),
            **evaluate.label_diagnostics(env, readout=universe.readout)}
    return {"config": {"counterfactual": cf[0].to_dict(), "lstm": lstm[0].to_dict(),
                       "teacher_variants": TEACHER_VARIANTS, "cf_variants": CF_VARIANTS,
                       "matched_mlp_hidden": MATCHED_MLP_HIDDEN, "conditions": list(CONDITIONS),
                       "battery": list(BATTERY), "n_train": n_tr, "n_eval": n_ev,
                       "readout": probes.settings(universe)["classification"],
                       "actions": sorted(int(a) for a in ACTIONS)},
            "seeds": seeds, "rows": rows, "indicator": indicator, "battery": battery, "task": task,
            "checks": {"stop_gradient": evaluate.stop_gradient_check([runs[c][0] for c in cf], cf[0].env)}}
