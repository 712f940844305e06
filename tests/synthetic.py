"""Synthetic data files with the experiments' schema, for the plots, prose and figure-reading tests.

Synthetic, not trained: each builder mirrors the payload of one experiment
(`uwm/experiments/<experiment>/compute.py`, rows per seed), with string keys for horizons as
JSON has them.
"""
from __future__ import annotations

import zlib

import numpy as np

SEEDS = [42, 123, 456]


UWM_CFG = {"d_sys": 8, "d_env": 2}


def _rng(tag: str):
    return np.random.default_rng(zlib.crc32(tag.encode()))  # not hash(): salted per process


def _base(name, seeds, profile="paper", **extra):
    return {"experiment": name, "profile": profile, "seeds": list(seeds),
            "provenance": {"command": f"python -m uwm run {name} --profile {profile}"}, **extra}


def invariants(seeds=SEEDS, profile="paper"):
    rng, n = _rng("inv"), 31
    rows = []
    for s in seeds:
        for dtype, eps in (("complex64", 1e-7), ("complex128", 1e-15)):
            drift = lambda: list(np.r_[0, rng.uniform(0.1, 1, n - 1) * eps])  # noqa: E731
            per = {"spectrum_drift": drift(), "purity_drift": drift(), "entropy_drift": drift(),
                   "purity": [0.07] * n, "entropy": [2.7] * n,
                   "reduced_purity": list(0.13 + rng.normal(0, 1e-3, n)),
                   "reduced_entropy": list(2.0 + rng.normal(0, 1e-2, n)),
                   "hs_from_start": list(np.r_[0, rng.uniform(0, 0.1, n - 1)]),
                   "reduced_hs_from_start": list(np.r_[0, rng.uniform(0, 0.05, n - 1)]),
                   "trace_error": [eps] * n, "min_eigenvalue": [-eps] * n}
            rows.append({"seed": s, "dtype": dtype, "n_states": 8,
                         "max_spectrum_drift": max(per["spectrum_drift"]),
                         "max_purity_drift": max(per["purity_drift"]),
                         "max_entropy_drift": max(per["entropy_drift"]), "per_step": per})
    return _base("invariants", seeds, profile, steps=list(range(n)), rows=rows,
                 config={"train": {"steps": 5000, "horizon": 5, "uwm": UWM_CFG}, "n_states": 8, "n_steps": 30})


def _collapse_row(rng, r2, rank, **kw):
    r2, rank = float(r2 + rng.normal(0, 0.02)), float(rank * rng.uniform(0.9, 1.1))
    return {"probe_r2": r2, "effective_rank": rank, "pairwise_distance": float(rng.uniform(0.1, 5)),
            "latent_dim": 12, "collapsed": r2 < 0.05 or rank < 2, **kw}


def collapse(seeds=SEEDS, profile="paper"):
    rng = _rng("col")
    spec = {"uwm": (0.9, 40), "lstm": (0.88, 8), "gru": (0.3, 1.5), "ortho": (0.2, 5), "mlp": (0.01, 6)}
    rows = [_collapse_row(rng, *spec[m], model=m, seed=s, parameters=6000) for m in spec for s in seeds]
    regs = ["none", "contrastive", "ema_only", "ema_vicreg", "ema_barlow", "ema_logdet"]
    sweep = [_collapse_row(rng, 0.95, 40, regulariser=g, seed=s) for g in regs for s in seeds]
    rows = [{**r, "final_loss": 0.5} for r in rows]
    lstm_protocols = [_collapse_row(rng, 0.1, 1.2, protocol=p, seed=seeds[0], overrides={"lr": 1e-3},
                                    final_loss=1e-9) for p in ("lr_1e-3", "no_ema")]
    return _base("collapse", seeds, profile, rows=rows, sweep=sweep, lstm_protocols=lstm_protocols,
                 rule="collapsed when probe R² < 0.05 or effective rank < 2.0",
                 config={"train": {"steps": 5000}, "encoders": list(spec), "regularisers": regs})


def context_probe(seeds=SEEDS, profile="paper"):
    rng = _rng("ctx")
    mean = {"uwm": 0.9, "lstm": 0.89, "ortho": 0.25, "gru": 0.2, "mlp": 0.02}
    rows = [{"model": m, "seed": s, "probe_r2": float(mu + rng.normal(0, 0.03)),
             "parameters": {"encoder": 1000, "predictor": 500, "total": 6000}}
            for m, mu in mean.items() for s in seeds]
    welch = {"t": 0.4, "p": 0.7} if len(seeds) > 1 else {"t": None, "p": None}
    return _base("context_probe", seeds, profile, rows=rows, welch={"uwm_vs_lstm": welch},
                 config={"train": {"steps": 5000}})


def blind_rollout(seeds=SEEDS, profile="paper", horizons=(1, 3, 5, 10, 20), retrieval=(1, 3, 5, 10)):
    rng = _rng("blind")
    rows = []
    for m in ("uwm", "lstm_mlp", "lstm_residual"):
        for s in seeds:
            teacher = {str(k): float(rng.uniform(0.5, 0.9)) for k in horizons}
            blind = {str(k): float(v - rng.uniform(0, 0.5)) for k, v in teacher.items()}
            rows.append({"model": m, "seed": s, "parameters": 6000, "teacher_r2": teacher, "blind_r2": blind,
                         "delta_r2": {k: teacher[k] - blind[k] for k in teacher},
                         "retrieval": {str(k): float(rng.uniform(0, 0.5)) for k in retrieval},
                         "retrieval_no_predictor": {str(k): float(rng.uniform(0, 0.1)) for k in retrieval},
                         "blind_target_distance": {str(k): 1.0 for k in horizons}})
    return _base("blind_rollout", seeds, profile, rows=rows, horizons=list(horizons),
                 retrieval_horizons=list(retrieval),
                 config={"train": {"steps": 5000, "horizon": 5}, "n_candidates": 500, "chance": 1 / 500})


CONDS = ["correct", "none", "shuffled_batch", "shuffled_time", "wrong"]


BATTERY = ["correct", "reversed", "base", "wrong", "shuffled_batch", "shuffled_time", "negated"]


def _indicator(rng, conds, one_class=False, **kw):
    def rep(acc, dist=True):
        out = {"accuracy": acc, "predicted_counts": [100, 0] if one_class else [48, 52],
               "mean_abs_margin": float(rng.uniform(0.5, 20))}
        if dist:
            out["latent_distance_to_target"] = float(rng.uniform(0.1, 2))
        return out
    return {"n_train": 1000, "n_eval": 100, "class_counts": [53, 47], "majority_accuracy": 0.53,
            "target": rep(float(rng.uniform(0.6, 0.9)), dist=False),
            "conditions": {c: rep(float(rng.uniform(0.5, 0.8))) for c in conds},
            "target_latent_spread": 1.0, **kw}


TEACHER_VARIANTS = {"teacher": {}, "teacher_small_h1": {"uwm": {"h1_init_scale": 3e-4}, "weight_decay": 1e-3},
                    "teacher_online_future": {"online_sees_future": True}}


CF_VARIANTS = {"cf_lr1e-3": {"lr": 1e-3}, "cf_mlp_head": {"uwm": {"head": "mlp"}}}


def action_binding(seeds=SEEDS, profile="paper",
                   protocols=("counterfactual", "teacher", "teacher_small_h1", "teacher_online_future",
                              "cf_lr1e-3", "cf_mlp_head")):
    rng = _rng("ab")
    rows = [{"model": "uwm", "protocol": p, "seed": s, "h1_h0_ratio": float(rng.uniform(0.02, 1.2)),
             "ratio_curve": [[0, 1.0], [50, 0.8], [99, float(rng.uniform(0.02, 1.2))]],
             "commutator_ratio": 0.6, "h1_init_scale": 0.1, "weight_decay": 1e-5, "parameters": 6924}
            for p in protocols for s in (seeds[:1] if p.startswith("cf_") else seeds)]
    models = ["uwm_cf", "lstm_cf", "lstm_cf_matched", "uwm_teacher"] + [
        f"uwm_{p}" for p in protocols if p not in ("counterfactual", "teacher")]
    indicator = [{"model": m, "seed": s, "parameters": 6000, "target_effective_rank": 10.0,
                  **_indicator(rng, CONDS, one_class=m == "lstm_cf")}
                 for m in models for s in (seeds[:1] if m.startswith("uwm_cf_") else seeds)]
    battery = [{"model": m, "seed": s, "commutator_ratio": 0.6,
                "hs_distance": {c: float(rng.uniform(0.008, 0.013)) for c in BATTERY}}
               for m in ("uwm_cf", "uwm_teacher") for s in seeds]
    task = {"oracle_flip_share": {c: 0.1 for c in ("none", "reversed", "negated", "wrong", "shuffled_batch",
                                                     "shuffled_time")},
            "n": 2000, "class_counts": [1028, 972], "last_token_accuracy": 0.57}
    return _base("action_binding", seeds, profile, rows=rows, indicator=indicator, battery=battery, task=task,
                 config={"counterfactual": {"steps": 5000, "env": {"horizon": 5}}, "conditions": CONDS,
                         "battery": BATTERY, "teacher_variants": TEACHER_VARIANTS, "cf_variants": CF_VARIANTS})


def ablations(seeds=SEEDS, profile="paper"):
    rng = _rng("abl")
    tuning = [[12, 3e-4], [32, 1e-4], [63, 1e-3], [255, 1e-3]]
    conds = ["correct", "wrong", "none", "shuffled_batch"]
    rows = [{"hidden": h, "lr": lr, "seed": s, "parameters": 6262, **_indicator(rng, conds)}
            for h, lr in tuning for s in seeds]
    sup = [{"hidden": h, "seed": s, "parameters": 1311, "correct": float(rng.uniform(0.9, 1)),
            "wrong": float(rng.uniform(0.8, 0.9))} for h in (12, 63, 255) for s in seeds]
    comp = lambda: {"target": float(rng.uniform(0, 1)), "blind": float(rng.uniform(-1, 1))}  # noqa: E731
    fs = [{"model": m, "seed": s, "target_mean_r2": 0.8, "blind_mean_r2": float(rng.uniform(0, 0.5)),
           "per_component": {"position": comp(), "velocity": comp()},
           "blind_velocity_sign_accuracy": 0.7, "target_velocity_sign_accuracy": 0.9}
          for m in ("uwm_cf", "lstm_cf_h12", "lstm_cf_h63") for s in seeds]
    return _base("ablations", seeds, profile, rows=rows, supervised=sup, full_state=fs,
                 config={"tuning": tuning, "supervised_hidden": [12, 63, 255], "conditions": conds,
                         "lstm": {"steps": 5000}})


BUILDERS = {"invariants": invariants, "collapse": collapse, "context_probe": context_probe,
            "blind_rollout": blind_rollout, "action_binding": action_binding, "ablations": ablations}
