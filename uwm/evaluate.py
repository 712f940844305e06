"""Latents of trained models on held-out data: what every probe experiment reads.

All evaluation data come from a generator seeded with `EVAL_SEED + offset`, disjoint from the
training stream (training draws from the run's own seed), so train/eval trajectories never
coincide; the probe's own train and test splits are separate trajectories too.
"""
from __future__ import annotations

import numpy as np
import torch

from . import density as dm
from . import probes
from .env import CONDITIONS, EnvConfig, indicator_set, perturbed_actions

EVAL_SEED = 10_000
"""Base seed of every evaluation set (training streams use the run seed)."""


def _t(x):
    return torch.from_numpy(np.ascontiguousarray(x))


@torch.no_grad()
def encode(model, tokens, actions, target: bool = False):
    """States of the online (or EMA target) encoder for a whole evaluation set."""
    return model.encode(_t(tokens), _t(actions), target=target)


@torch.no_grad()
def latent(model, state) -> np.ndarray:
    """(N, D) float64 probe features: 63 of Tr_env ρ for UWM, z for the vector JEPAs."""
    return model.latent(state).double().numpy()


@torch.no_grad()
def rollout(model, state, actions, h1_scale: float = 1.0):
    """Blind rollout P_k of a state under (N, k) action indices."""
    return model.predict(state, _t(actions), h1_scale=h1_scale)


def indicator(model, env: EnvConfig, n_train: int = 1000, n_eval: int = 500, seed: int = 0,
              conditions=("correct", "none", "shuffled_batch", "shuffled_time", "wrong"), *,
              readout: str) -> dict:
    """The hidden-velocity indicator (protocol §4 row 05).

    A linear readout is fitted on target-encoder latents E_ξ(o≤t+K) of `n_train` trajectories
    (true actions) and evaluated on blind rollouts P_K(E_θ(o≤t), a) of `n_eval` other
    trajectories under each action condition; labels are always 1[v_{t+K} > 0] of the true
    trajectory. Also reports the readout on the eval set's own target latents ("target"),
    class counts, majority accuracy, margins, and the latent distance predicted ↔ target.
    `readout` is the universe's (`Universe.readout`)."""
    t, K = env.t_now, env.horizon
    rng = np.random.default_rng(EVAL_SEED + seed)
    tr, ev = indicator_set(env, n_train, rng), indicator_set(env, n_eval, rng)
    Z_tr = latent(model, encode(model, tr.context.tokens, tr.context.actions[:, : t + K], True))
    clf = probes.logistic_readout(Z_tr, tr.labels, readout=readout)
    tgt_state = encode(model, ev.context.tokens, ev.context.actions[:, : t + K], True)
    Z_tgt = latent(model, tgt_state)
    ctx = encode(model, ev.context.tokens[:, : t + 1], ev.context.actions[:, :t])
    out = {"n_train": n_train, "n_eval": n_eval,
           "class_counts": [int((ev.labels == c).sum()) for c in (0, 1)],
           "majority_accuracy": float(max(ev.labels.mean(), 1 - ev.labels.mean())),
           "target": probes.readout_report(clf, Z_tgt, ev.labels), "conditions": {}}
    true_a = ev.context.actions[:, t : t + K]
    crng = np.random.default_rng(EVAL_SEED + seed + 1)
    for c in conditions:
        a = perturbed_actions(c, true_a, crng)
        Z = latent(model, rollout(model, ctx, a))
        rep = probes.readout_report(clf, Z, ev.labels)
        rep["latent_distance_to_target"] = float(np.linalg.norm(Z - Z_tgt, axis=1).mean())
        out["conditions"][c] = rep
    out["target_latent_spread"] = float(np.linalg.norm(Z_tgt - Z_tgt.mean(0), axis=1).mean())
    return out


def oracle_flip_shares(env: EnvConfig, n: int = 2000, seed: int = 0) -> dict:
    """Share of indicator labels the simulator flips when the true actions are replaced
    (noise-free oracle from the true s_t): can any model show action sensitivity here?"""
    from .env import oracle_labels

    rng = np.random.default_rng(EVAL_SEED + seed)
    ind = indicator_set(env, n, rng)
    t, K = env.t_now, env.horizon
    a = ind.context.actions[:, t : t + K]
    base = oracle_labels(env, ind.context, a)
    return {c: float((oracle_labels(env, ind.context, perturbed_actions(c, a, rng)) != base).mean())
            for c in CONDITIONS if c != "correct"}


def label_diagnostics(env: EnvConfig, n: int = 2000, seed: int = 0, *, readout: str) -> dict:
    """Task balance and leakage: class counts and the held-out accuracy of a readout that sees
    only the last observed token (one-hot), with the universe's readout."""
    rng = np.random.default_rng(EVAL_SEED + seed)
    ind = indicator_set(env, n, rng)
    X = np.eye(env.vocab_size)[ind.last_token]
    half = n // 2
    clf = probes.logistic_readout(X[:half], ind.labels[:half], readout=readout)
    return {"n": n, "class_counts": [int((ind.labels == c).sum()) for c in (0, 1)],
            "last_token_accuracy": float(clf.score(X[half:], ind.labels[half:]))}


@torch.no_grad()
def hs_battery(model, env: EnvConfig, n: int = 500, seed: int = 0,
               conditions=("correct", "reversed", "base", "wrong", "shuffled_batch",
                           "shuffled_time", "negated")) -> dict:
    """HS distance ‖ρ̂_{t+K} − ρ̃⁺_{t+K}‖_F of the final predicted state to the correct
    counterfactual target E_ξ(o≤t ‖ Sim(s_t, ã)) under test-time action conditions.
    'base' is the base dynamics: the true ã with H1 switched off (U = exp(−iH0Δt))."""
    from .env import counterfactual, sample_actions, trajectories

    t, K = env.t_now, env.horizon
    rng = np.random.default_rng(EVAL_SEED + 7 + seed)
    b = trajectories(env, n, t + 1, rng)
    cf_a = sample_actions(rng, (n, K))
    full = counterfactual(env, b, t, cf_a, rng)
    target = encode(model, full.tokens, full.actions[:, : t + K], True)
    ctx = encode(model, b.tokens, b.actions[:, :t])
    out = {}
    for c in conditions:
        if c == "base":
            pred = rollout(model, ctx, cf_a, h1_scale=0.0)
        else:
            pred = rollout(model, ctx, perturbed_actions(c, cf_a, rng))
        d = dm.hs_distance(pred, target).double().numpy()
        out[c] = float(d.mean())
    return out


def context_set(env: EnvConfig, n: int, seed: int, window: int | None = None):
    """`n` held-out actuated trajectories with `window` context steps (default: the full
    context) plus one more step; returns tokens, actions and the hidden x, v."""
    from .env import trajectories

    w = window or env.context_len
    rng = np.random.default_rng(EVAL_SEED + 100 + seed)
    return trajectories(env, n, w + 1, rng), w


def context_latents(model, env: EnvConfig, n: int, seed: int, window: int | None = None,
                    target: bool = False):
    """Frozen-encoder latents of `window`-step contexts and the hidden state around them.

    Returns (Z (n, D), targets dict with v_now, x_now, v_next)."""
    b, w = context_set(env, n, seed, window)
    Z = latent(model, encode(model, b.tokens[:, :w], b.actions[:, : w - 1], target))
    return Z, {"v_now": b.v[:, w - 1], "x_now": b.x[:, w - 1], "v_next": b.v[:, w]}


def stop_gradient_check(models, env: EnvConfig) -> dict:
    """Is the target branch of each trained UWM-JEPA cut from the gradient? The target encoder
    must be frozen and neither h⁺ nor the online φ head's output may carry a gradient. Made
    where the runs are trained and recorded in the data file (`checks.stop_gradient`), so that
    the audit judges the recorded result and never builds a model itself."""
    T = int(env.context_len)
    tok = torch.zeros((2, T), dtype=torch.long)
    act = torch.zeros((2, T - 1), dtype=torch.long)
    bad = 0
    with torch.enable_grad():  # the question is whether sg[] cuts a gradient that would flow
        for model in models:
            frozen = not any(p.requires_grad for p in model.target_encoder.parameters())
            h_plus = model.project_target(model.encode(tok, act, target=True))
            h_online = model.project_target(model.encode(tok, act))  # sg[] also on the online φ head
            bad += not (frozen and not h_plus.requires_grad and not h_online.requires_grad)
    ok = bad == 0 and len(models) > 0
    text = (f"target encoder frozen, h⁺ carries no gradient ({len(models)} trained models)" if ok else
            f"gradient reaches the target branch in {bad} of {len(models)} trained models")
    return {"ok": ok, "text": text, "n_models": len(models)}

