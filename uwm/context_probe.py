"""Experiment 03: the held-out context probe (Fig. 4).

Each encoder of the collapse dashboard (same runs: `collapse.DEFAULT`, reused from the run
cache for the seeds they share) is frozen; it reads a short context window of `WINDOW` steps
and a linear probe predicts the hidden velocity of the next step, v_{w}. Probe training and
evaluation trajectories are disjoint (separate evaluation seeds); 1000 evaluation examples.
UWM vs LSTM by Welch's t-test over the five seeds.
"""
from __future__ import annotations

from . import experiments as ex
from . import probes
from .collapse import DEFAULT, ENCODERS
from .evaluate import context_latents

REQUIRED = ("rows", "config", "welch")
WINDOW = 9
"""Context window of the probe (choose): 9 steps = 3 observed tokens (t = 0, 3, 6); the
training context is 15 steps."""


def compute(profile: str, seeds=None, jobs: int = 1) -> dict:
    prof = ex.get_profile(profile)
    seeds = list(seeds or prof.seeds5)
    cfgs = [ex.base_config(prof, model=m, seed=s, **DEFAULT) for m in ENCODERS for s in seeds]
    rows = []
    for cfg, (model, rec) in zip(cfgs, ex.train.train_many(cfgs, jobs)):
        Z_tr, y_tr = context_latents(model, cfg.env, prof.n_train, seed=2, window=WINDOW)
        Z_ev, y_ev = context_latents(model, cfg.env, prof.n_eval, seed=3, window=WINDOW)
        rows.append({"model": cfg.model, "seed": cfg.seed,
                     "parameters": rec["parameters"],
                     "probe_r2": probes.linear_probe_r2(Z_tr, y_tr["v_next"], Z_ev, y_ev["v_next"])})
    r2 = {m: [r["probe_r2"] for r in rows if r["model"] == m] for m in ENCODERS}
    welch = probes.welch(r2["uwm"], r2["lstm"]) if len(seeds) > 1 else {"t": None, "p": None}
    return {"config": {"train": cfgs[0].to_dict(), "window": WINDOW, "n_train": prof.n_train,
                       "n_eval": prof.n_eval, "probe": probes.PROBE_SETTINGS["regression"],
                       "probe_target": f"v_{{w}} (hidden velocity one step after a {WINDOW}-step window)"},
            "seeds": seeds, "rows": rows, "welch": {"uwm_vs_lstm": welch}}
