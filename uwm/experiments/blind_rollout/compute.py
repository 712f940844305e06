"""Experiment 04: blind rollout (Fig. 3, Table 3).

UWM-JEPA and LSTM-JEPA with a plain and with a residual MLP predictor, trained action-free
(passive spring, a = 0) at k = 5, on the reporting seeds. At each horizon k a frozen linear probe is fitted
on target latents E_ξ(o≤t+k) of training trajectories to the hidden state (x, v)_{t+k}:

- teacher R²: the probe on held-out target latents;
- blind R²: the same probe on the predicted latents P_k(E_θ(o≤t)), no observation after t;
- ΔR² = teacher − blind.

Top-1 retrieval: the predicted latent of example i must be nearest to the target latent of
example i among `n_candidates` held-out targets; the no-predictor baseline uses the context
latent E_θ(o≤t) itself; chance is 1/n_candidates.

Diagnostics of the blind R² (why blind latents can sit far from the target latents):

- blind-fitted R²: a probe fitted on the blind latents themselves (training set) and applied to
  held-out blind latents. High while the blind R² is low: the rollout keeps the hidden state,
  in coordinates the target-fitted probe does not read;
- for UWM-JEPA, Theorem S1's split of the squared HS distance ‖ρ̂ − σ‖² between prediction and
  target into the part no unitary can remove, ‖λ↓(ρ̂) − λ↓(σ)‖² (the target was measured k more
  times, the prediction keeps the context's spectrum), and the rest;
- for UWM-JEPA, the orbit-projected probe (Corollary S2): fitted on the targets moved onto the
  prediction's unitary orbit (σ's eigenvectors, ρ̂'s spectrum), applied to held-out blind
  states. The part of the gap it closes is the spectrum's.
"""
from __future__ import annotations

import numpy as np
import torch

from ... import density as dm
from ... import experiments as ex
from ... import probes
from ...env import trajectories
from ...evaluate import EVAL_SEED, encode, latent

REQUIRED = ("rows", "config", "horizons", "retrieval_horizons")
HORIZONS = (1, 3, 5, 10, 20)
RETRIEVAL_HORIZONS = (1, 3, 5, 10)
VARIANTS = {"uwm": {"model": "uwm"},
            "lstm_mlp": {"model": "lstm"},
            "lstm_residual": {"model": "lstm", "predictor": "residual"}}


PASSIVE_WEIGHT_DECAY = 0.0
"""Action-free runs train without weight decay (all three models alike): with a = 0 the action
generator H1 receives no loss gradient, and Adam's coupled weight decay alone drives it to
exactly zero within the 5000 steps, which leaves ‖[H0,H1]‖/(‖H0‖‖H1‖) undefined (0/0)."""


def config(prof, universe, variant: str, seed: int):
    """The action-free run of `variant` (`VARIANTS`), as notebook 04 trains it in `universe`."""
    from dataclasses import replace

    spec = VARIANTS[variant]
    cfg = ex.base_config(prof, universe, model=spec["model"], target="passive", seed=seed,
                         weight_decay=PASSIVE_WEIGHT_DECAY)
    if "predictor" in spec:
        cfg = replace(cfg, vector=replace(cfg.vector, predictor=spec["predictor"]))
    return cfg


@torch.no_grad()
def _latents(model, env, n: int, seed: int):
    """Target latents, predicted latents (k = 1…20) and hidden (x, v) per horizon; for
    UWM-JEPA also the orbit-projected target latents and the spectrum / HS distances."""
    t, K = env.t_now, max(HORIZONS)
    rng = np.random.default_rng(EVAL_SEED + 200 + seed)
    b = trajectories(env, n, t + K + 1, rng, passive=True)
    ctx = encode(model, b.tokens[:, : t + 1], b.actions[:, :t])
    steps = model.predict_steps(ctx, torch.from_numpy(b.actions[:, t : t + K]))
    out = {"context": latent(model, ctx), "orbit": {}, "spectrum_gap": {}, "hs_sq": {}}
    for k in range(1, K + 1):
        tgt = encode(model, b.tokens[:, : t + k + 1], b.actions[:, : t + k], target=True)
        out[k] = (latent(model, tgt), latent(model, steps[k - 1]),
                  np.stack([b.x[:, t + k], b.v[:, t + k]], 1))
        if model.kind == "uwm":  # spectra in double: the split is a difference of small numbers
            pred, sigma = steps[k - 1].to(torch.complex128), tgt.to(torch.complex128)
            out["orbit"][k] = latent(model, dm.orbit_projection(pred, sigma))
            out["spectrum_gap"][k] = float(dm.spectrum_mismatch(pred, sigma).mean())
            out["hs_sq"][k] = float(dm.hs_distance_sq(pred, sigma).mean())
    return out


def evaluate_run(model, env, prof, probe: str) -> dict:
    """Teacher and blind R² (the `probe` of the universe), retrieval and, for UWM-JEPA, the orbit
    and spectrum measures of one trained run, per horizon."""
    tr, ev = _latents(model, env, prof.n_train, 0), _latents(model, env, prof.n_eval, 1)
    res = {"teacher_r2": {}, "blind_r2": {}, "delta_r2": {}, "retrieval": {},
           "retrieval_no_predictor": {}, "blind_target_distance": {}, "blind_fit_r2": {}}
    if model.kind == "uwm":
        res.update(orbit_teacher_r2={}, orbit_blind_r2={}, spectrum_gap={}, hs_sq={})
    for k in HORIZONS:
        fit = probes.ridge_probe(tr[k][0], tr[k][2], probe=probe)
        teacher, blind = probes.r2(fit, ev[k][0], ev[k][2]), probes.r2(fit, ev[k][1], ev[k][2])
        res["teacher_r2"][k], res["blind_r2"][k], res["delta_r2"][k] = teacher, blind, teacher - blind
        res["blind_target_distance"][k] = float(np.linalg.norm(ev[k][1] - ev[k][0], axis=1).mean())
        res["blind_fit_r2"][k] = probes.linear_probe_r2(tr[k][1], tr[k][2], ev[k][1], ev[k][2], probe=probe)
        if model.kind == "uwm":
            orbit = probes.ridge_probe(tr["orbit"][k], tr[k][2], probe=probe)
            res["orbit_teacher_r2"][k] = probes.r2(orbit, ev["orbit"][k], ev[k][2])
            res["orbit_blind_r2"][k] = probes.r2(orbit, ev[k][1], ev[k][2])
            res["spectrum_gap"][k], res["hs_sq"][k] = ev["spectrum_gap"][k], ev["hs_sq"][k]
    n = prof.n_candidates
    for k in RETRIEVAL_HORIZONS:
        res["retrieval"][k] = probes.top1_retrieval(ev[k][1][:n], ev[k][0][:n])
        res["retrieval_no_predictor"][k] = probes.top1_retrieval(ev["context"][:n], ev[k][0][:n])
    return {key: {str(k): v for k, v in d.items()} for key, d in res.items()}


def _variants(prof, seeds, universe) -> list:
    return [(v, config(prof, universe, v, s)) for v in VARIANTS for s in list(seeds or prof.seeds)]


def configs(prof, seeds, universe) -> list:
    return [c for _, c in _variants(prof, seeds, universe)]


def compute(prof, seeds, universe, runner, data_dir) -> dict:
    seeds = list(seeds or prof.seeds)
    cfgs = _variants(prof, seeds, universe)
    runs = runner.train_many([c for _, c in cfgs])
    rows = []
    for (variant, cfg), (model, rec) in zip(cfgs, runs):
        rows.append({"model": variant, "seed": cfg.seed, "parameters": rec["parameters"]["total"],
                     "final_loss": rec["final_loss"], **evaluate_run(model, cfg.env, prof, universe.probe)})
    return {"config": {"train": cfgs[0][1].to_dict(), "variants": VARIANTS,
                       "n_train": prof.n_train, "n_eval": prof.n_eval,
                       "n_candidates": prof.n_candidates, "chance": 1 / prof.n_candidates,
                       "probe": probes.settings(universe)["regression"],
                       "probe_target": "(x, v) at t+k, R² averaged over the two",
                       "retrieval_space": "probe latent (63 ρ_S features / z), Euclidean"},
            "seeds": seeds, "horizons": list(HORIZONS),
            "retrieval_horizons": list(RETRIEVAL_HORIZONS), "rows": rows}
