"""Regime fingerprints of a trained model: quantities that say *what kind* of model it is, not
whether a claim holds (notebook 11).

The authors' result files record, beside their claims, where their trained UWM-JEPA lives: a
state next to the maximally mixed I/16, high-rank latents, a context latent that
retrieves its own next target. These functions measure the same quantities on one of our trained
models, on held-out data, with the definitions the authors' files imply (`uwm.authors`):

- the context states' joint and reduced purity tr ρ², tr ρ_S² and von Neumann entropies, and
  ‖ρ − I/16‖_F, the distance to the maximally mixed state;
- the HS distance from the start along a 30-step blind rollout, raw and divided by ‖ρ − I/16‖
  (the rollout's geometry relative to the state's scale);
- ‖H0‖_F, ‖H1‖_F and the commutator in both conventions, ‖[H0,H1]‖/(‖H0‖‖H1‖) and the authors'
  ‖[H0,H1]‖/(2‖H0‖‖H1‖);
- the effective rank and spread of the context latents (the collapse dashboard's measures);
- for a counterfactual-trained model, the action battery's HS distances, raw and relative to
  the correct actions' (`uwm.evaluate.hs_battery`).

The probe-based fingerprints (teacher R² over k, retrieval with and without the predictor) are
the blind-rollout experiment's own evaluation (`uwm.experiments.blind_rollout`).
"""
from __future__ import annotations

import math

import numpy as np
import torch

from . import density as dm
from . import probes
from .env import A0, sample_actions
from .evaluate import EVAL_SEED, context_latents, context_set, encode

ROLLOUT_STEPS = 30
"""Steps of the blind rollout whose HS-from-start curve is recorded (the authors' invariants file)."""
N_STATES = 256
"""Held-out context states per model for the state fingerprints."""


@torch.no_grad()
def states(model, env, passive: bool, n: int = N_STATES, seed: int = 0) -> dict:
    """Purity, entropy and distance to I/16 of `n` held-out context states, and the 30-step
    rollout's HS distance from the start. A passive (action-free) model rolls under the zero
    action, any other under uniform random actions, as the invariants experiment does."""
    b, w = context_set(env, n, seed)
    rho = encode(model, b.tokens[:, :w], b.actions[:, : w - 1]).to(torch.complex128)
    rho = rho / dm.trace(rho).real[..., None, None]
    D = rho.shape[-1]
    rs = dm.partial_trace_env(rho, model.cfg.d_env)
    dist = dm.hs_distance(rho, dm.maximally_mixed(rho.shape[:-2], rho.dtype, D))
    rng = np.random.default_rng(EVAL_SEED + 300 + seed)
    if passive:
        actions = np.full((n, ROLLOUT_STEPS), A0)  # the index of action 0
    else:
        actions = sample_actions(rng, (n, ROLLOUT_STEPS))
    U = model.predictor(exact=True).to(torch.complex128)
    hs, cur = [0.0], rho
    for k in range(ROLLOUT_STEPS):
        Uk = U[torch.from_numpy(actions[:, k])]
        cur = Uk @ cur @ Uk.mH
        hs.append(float(dm.hs_distance(cur, rho).mean()))
    d = float(dist.mean())
    return {"purity": float(dm.purity(rho).mean()), "reduced_purity": float(dm.purity(rs).mean()),
            "entropy": float(dm.von_neumann_entropy(rho).mean()),
            "reduced_entropy": float(dm.von_neumann_entropy(rs).mean()),
            "distance_to_mixed": d, "max_entropy": math.log(D),
            "hs_from_start": hs, "hs_from_start_relative": [h / d for h in hs],
            "n_states": n, "rollout_actions": "zero" if passive else "uniform random"}


@torch.no_grad()
def generators(model) -> dict:
    """‖H0‖_F, ‖H1‖_F of the predictor and the commutator in both conventions."""
    H0, H1 = model.predictor.H0(), model.predictor.H1()
    n0, n1 = float(torch.linalg.matrix_norm(H0)), float(torch.linalg.matrix_norm(H1))
    comm = float(torch.linalg.matrix_norm(H0 @ H1 - H1 @ H0))
    rel = comm / (n0 * n1) if n0 * n1 > 0 else 0.0  # a vanished H1 commutes trivially (0, not 0/0)
    return {"h0_norm": n0, "h1_norm": n1, "h1_h0_ratio": n1 / n0 if n0 else 0.0,
            "commutator_norm": comm, "commutator_ratio": rel, "commutator_ratio_authors": rel / 2}


def latents(model, env, prof) -> dict:
    """Effective rank and spread (mean pairwise distance) of held-out context latents."""
    Z, _ = context_latents(model, env, prof.n_eval, seed=1)
    return {"effective_rank": probes.effective_rank(Z),
            "pairwise_distance": probes.mean_pairwise_distance(Z[:300]),
            "latent_dim": int(Z.shape[1])}


def battery(model, env, prof) -> dict:
    """The action battery's HS distances (`evaluate.hs_battery`), raw and divided by the
    correct actions' distance."""
    from .evaluate import hs_battery

    raw = hs_battery(model, env, n=prof.n_eval // 2)
    return {"hs": raw, "hs_relative": {c: v / raw["correct"] for c, v in raw.items()}}
