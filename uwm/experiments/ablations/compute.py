"""Experiment 06: LSTM-CF tuning, the supervised recurrent control, the full-state probe
(Tables S2–S3 and the supplement's full-state numbers).

- LSTM-JEPA-CF at 5000 steps over (hidden, lr) ∈ {(12, 3e-4), (32, 1e-4), (63, 1e-3),
  (255, 1e-3)} × the reporting seeds: indicator readout on target latents and on blind rollouts under
  correct / wrong / no-action / shuffled actions (`evaluate.indicator`, as in notebook 05).
- The supervised control (not a JEPA), hidden 12 / 63 / 255, 3000 steps, batch 64, lr 1e-3:
  accuracy with correct and with wrong actions.
- Full-state probe, UWM-CF and LSTM-CF (the notebook-05 runs) plus LSTM-CF h = 63: a ridge
  probe on target latents to (x, v)_{t+K}; R² on target vs blind latents and the blind
  velocity-sign accuracy.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch

from ... import evaluate
from ... import experiments as ex
from ... import probes
from ...env import indicator_set
from ...train import supervised_batch

REQUIRED = ("rows", "config", "supervised", "full_state")
TUNING = ((12, 3e-4), (32, 1e-4), (63, 1e-3), (255, 1e-3))
SUPERVISED_HIDDEN = (12, 63, 255)
CONDITIONS = ("correct", "wrong", "none", "shuffled_batch")


def _lstm_cf(prof, universe, hidden, lr, seed):
    cfg = ex.base_config(prof, universe, model="lstm", target="counterfactual", seed=seed, lr=lr)
    return replace(cfg, vector=replace(cfg.vector, hidden=hidden))


def _supervised(prof, universe, hidden, seed):
    cfg = ex.base_config(prof, universe, model="supervised", target="label", seed=seed, batch=64)
    return replace(cfg, vector=replace(cfg.vector, hidden=hidden))


@torch.no_grad()
def supervised_accuracy(model, cfg, n: int, seed: int) -> dict:
    out = {}
    for cond in ("correct", "wrong"):
        rng = np.random.default_rng(evaluate.EVAL_SEED + 400 + seed)  # same examples per condition
        tok, act, y = supervised_batch(cfg, rng, n=n, actions=cond)
        out[cond] = float(((model(tok, act) > 0).float() == y).float().mean())
    return out


@torch.no_grad()
def full_state(model, env, n_train: int, n_eval: int, seed: int, probe: str) -> dict:
    t, K = env.t_now, env.horizon
    rng = np.random.default_rng(evaluate.EVAL_SEED + 500 + seed)
    sets = [indicator_set(env, n, rng) for n in (n_train, n_eval)]
    lat = []
    for s in sets:
        c = s.context
        tgt = evaluate.latent(model, evaluate.encode(model, c.tokens, c.actions[:, : t + K], True))
        ctx = evaluate.encode(model, c.tokens[:, : t + 1], c.actions[:, :t])
        blind = evaluate.latent(model, evaluate.rollout(model, ctx, c.actions[:, t : t + K]))
        lat.append((tgt, blind, np.stack([c.x[:, t + K], c.v[:, t + K]], 1)))
    (tr_t, _, y_tr), (ev_t, ev_b, y_ev) = lat
    fit = probes.ridge_probe(tr_t, y_tr, probe=probe)
    from sklearn.metrics import r2_score

    per = {name: {"target": float(r2_score(y_ev[:, i], fit.predict(ev_t)[:, i])),
                  "blind": float(r2_score(y_ev[:, i], fit.predict(ev_b)[:, i]))}
           for i, name in enumerate(("position", "velocity"))}
    v_hat = fit.predict(ev_b)[:, 1]
    return {"target_mean_r2": probes.r2(fit, ev_t, y_ev), "blind_mean_r2": probes.r2(fit, ev_b, y_ev),
            "per_component": per,
            "blind_velocity_sign_accuracy": float(((v_hat > 0) == (y_ev[:, 1] > 0)).mean()),
            "target_velocity_sign_accuracy": float(((fit.predict(ev_t)[:, 1] > 0) == (y_ev[:, 1] > 0)).mean())}


def plan(prof, seeds, universe) -> tuple[list, list, list]:
    """Table S2's runs (hidden, lr, config), the supervised control's (hidden, config) and
    notebook 05's UWM-JEPA runs."""
    seeds = list(seeds or prof.seeds)
    tuning = [(h, lr, _lstm_cf(prof, universe, h, lr, s)) for h, lr in TUNING for s in seeds]
    sup = [(h, _supervised(prof, universe, h, s)) for h in SUPERVISED_HIDDEN for s in seeds]
    uwm_cf = [ex.base_config(prof, universe, model="uwm", target="counterfactual", seed=s) for s in seeds]
    return tuning, sup, uwm_cf


def configs(prof, seeds, universe) -> list:
    tuning, sup, uwm_cf = plan(prof, seeds, universe)
    return [c for *_, c in tuning] + [c for _, c in sup] + uwm_cf


def compute(prof, seeds, universe, runner, data_dir) -> dict:
    seeds = list(seeds or prof.seeds)
    tuning, sup, uwm_cf = plan(prof, seeds, universe)
    every = configs(prof, seeds, universe)
    runs = dict(zip(every, runner.train_many(every)))
    n_tr, n_ev = prof.n_train, min(prof.n_eval, 500)
    rows = []
    for h, lr, cfg in tuning:
        model, rec = runs[cfg]
        res = evaluate.indicator(model, cfg.env, n_tr, n_ev, seed=cfg.seed, conditions=CONDITIONS,
                                 readout=universe.readout)
        rows.append({"hidden": h, "lr": lr, "seed": cfg.seed, "parameters": rec["parameters"]["total"],
                     "final_loss": rec["final_loss"], **res})
    supervised = []
    for h, cfg in sup:
        model, rec = runs[cfg]
        supervised.append({"hidden": h, "seed": cfg.seed, "parameters": rec["parameters"]["total"],
                           "final_loss": rec["final_loss"], **supervised_accuracy(model, cfg, n_ev, cfg.seed)})
    fs = []
    for label, cfg in ([("uwm_cf", c) for c in uwm_cf]
                       + [(f"lstm_cf_h{h}", c) for h, lr, c in tuning if h in (12, 63)]):
        model, _ = runs[cfg]
        fs.append({"model": label, "seed": cfg.seed, **full_state(model, cfg.env, n_tr, n_ev, cfg.seed, universe.probe)})
    return {"config": {"tuning": [list(t) for t in TUNING], "supervised_hidden": list(SUPERVISED_HIDDEN),
                       "lstm": tuning[0][2].to_dict(), "supervised": sup[0][1].to_dict(),
                       "conditions": list(CONDITIONS), "n_train": n_tr, "n_eval": n_ev,
                       "readout": probes.settings(universe)["classification"],
                       "probe": probes.settings(universe)["regression"]},
            "seeds": seeds, "rows": rows, "supervised": supervised, "full_state": fs}
