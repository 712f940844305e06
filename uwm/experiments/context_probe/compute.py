"""Experiment 03: the held-out context probe (Fig. 4).

Each encoder of the collapse dashboard (same runs: `collapse.DEFAULT`, reused from the run
cache for the seeds they share) is frozen; it reads a short context window of `WINDOW` steps
and a linear probe predicts the hidden velocity of the next step, v_{w}. Probe training and
evaluation trajectories are disjoint (separate evaluation seeds); 1000 evaluation examples.
UWM vs LSTM by Welch's t-test over the five seeds.

Diagnostics of a low probe R² (why an encoder does not carry the velocity): the same probe on
the untrained encoder of the same seed (does training add or remove the information?), probes
of the current position and velocity, and two encoder-free baselines on the same examples,
one-hot codes of the last observed token and of the last two observed tokens (what an encoder
that only remembers recent observations can reach).
"""
from __future__ import annotations

import numpy as np

from ... import experiments as ex
from ... import probes
from ... import train
from ...evaluate import context_latents, context_set
from ...provenance import set_determinism
from ..collapse.compute import DEFAULT, ENCODERS

REQUIRED = ("rows", "config", "welch")
WINDOW = 9
"""Context window of the probe (choose): 9 steps = 3 observed tokens (t = 0, 3, 6); the
training context is 15 steps."""


def configs(prof, seeds, universe) -> list:
    """The collapse dashboard's runs (one training, two uses)."""
    return [ex.base_config(prof, universe, model=m, seed=s, **DEFAULT)
            for m in ENCODERS for s in list(seeds or prof.seeds)]


def compute(prof, seeds, universe, runner, data_dir) -> dict:
    seeds = list(seeds or prof.seeds)
    cfgs = configs(prof, seeds, universe)
    probe = universe.probe
    rows = []
    for cfg, (model, rec) in zip(cfgs, runner.train_many(cfgs)):
        Z_tr, y_tr = context_latents(model, cfg.env, prof.n_train, seed=2, window=WINDOW)
        Z_ev, y_ev = context_latents(model, cfg.env, prof.n_eval, seed=3, window=WINDOW)
        set_determinism(cfg.seed, cfg.threads)  # the initialisation `train.train` starts from
        init = train.build_model(cfg).eval()
        U_tr, _ = context_latents(init, cfg.env, prof.n_train, seed=2, window=WINDOW)
        U_ev, _ = context_latents(init, cfg.env, prof.n_eval, seed=3, window=WINDOW)
        rows.append({"model": cfg.model, "seed": cfg.seed,
                     "parameters": rec["parameters"],
                     "probe_r2": probes.linear_probe_r2(Z_tr, y_tr["v_next"], Z_ev, y_ev["v_next"], probe=probe),
                     "untrained_probe_r2": probes.linear_probe_r2(U_tr, y_tr["v_next"], U_ev, y_ev["v_next"], probe=probe),
                     "probe_r2_x_now": probes.linear_probe_r2(Z_tr, y_tr["x_now"], Z_ev, y_ev["x_now"], probe=probe),
                     "probe_r2_v_now": probes.linear_probe_r2(Z_tr, y_tr["v_now"], Z_ev, y_ev["v_now"], probe=probe)})
    r2 = {m: [r["probe_r2"] for r in rows if r["model"] == m] for m in ENCODERS}
    env = cfgs[0].env
    (tr, w), (ev, _) = context_set(env, prof.n_train, 2, WINDOW), context_set(env, prof.n_eval, 3, WINDOW)
    baselines = {f"last_{n}_tokens": probes.linear_probe_r2(
        _last_tokens(env, tr.tokens[:, :w], n), tr.v[:, w], _last_tokens(env, ev.tokens[:, :w], n), ev.v[:, w], probe=probe)
        for n in (1, 2)}
    welch = probes.welch(r2["uwm"], r2["lstm"]) if len(seeds) > 1 else {"t": None, "p": None}
    return {"config": {"train": cfgs[0].to_dict(), "window": WINDOW, "n_train": prof.n_train,
                       "n_eval": prof.n_eval, "probe": probes.settings(universe)["regression"],
                       "probe_target": f"v_{{w}} (hidden velocity one step after a {WINDOW}-step window)"},
            "seeds": seeds, "rows": rows, "welch": {"uwm_vs_lstm": welch},
            "token_baselines": baselines}


def _last_tokens(env, tokens: np.ndarray, n: int) -> np.ndarray:
    """One-hot codes of the last `n` observed tokens of each window, concatenated (N, n·bins)."""
    seen = [j for j in range(tokens.shape[1]) if (tokens[:, j] != env.mask_token).all()][-n:]
    eye = np.eye(env.n_bins)
    return np.concatenate([eye[tokens[:, j]] for j in seen], 1)
