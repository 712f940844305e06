"""Experiment 02: the collapse dashboard and the anti-collapse sweep (Fig. S2, Table S1).

Dashboard: five JEPA encoders (UWM, LSTM, GRU, orthogonal RNN, MLP) × the reporting seeds, trained with
the default JEPA (teacher-forced target, EMA, no extra regulariser); on 1000 held-out
contexts we measure the covariance effective rank of the latent, the mean pairwise latent
distance, and a held-out linear probe's R² on the hidden velocity v_t. A seed fails the
paper's rule when R² < 0.05 or rank < 2 (`COLLAPSE_RULE`, fixed before any run).

Sweep: UWM-JEPA under six protocols × the reporting seeds, the same held-out probe.
"""
from __future__ import annotations

from ... import experiments as ex
from ... import probes
from ... import protocols, train
from ...evaluate import context_latents, stop_gradient_check
from ...train import REGULARISERS

REQUIRED = ("rows", "sweep", "config", "rule")
ENCODERS = ("uwm", "lstm", "gru", "ortho", "mlp")
R2_MIN, RANK_MIN = 0.05, 2.0
COLLAPSE_RULE = f"collapsed when probe R² < {R2_MIN} or effective rank < {RANK_MIN}"
DEFAULT = {"target": "teacher"}
"""The representation-learning run shared by notebooks 02 and 03 (one training, two uses):
teacher target, and otherwise the universe's protocol (for a vector JEPA in the tuned universe
its regulariser, too, is the recipe's)."""


LSTM_PROTOCOLS = {
    "l2_loss": {"loss_norm": "l2"},
    "lr_1e-3": {"lr": 1e-3},
    "no_ema": {"regulariser": "none"},
    "vicreg_w1": {"regulariser": "ema_vicreg", "reg_weight": 1.0},
    "barlow": {"regulariser": "ema_barlow"},
}
"""What we tried to keep the LSTM-JEPA from collapsing (first seed only): the BYOL-form
L2-normalised loss, a larger learning rate, no EMA (τ = 0), VICReg on the encoder latent at
weight 1, Barlow Twins. Reported in notebook 02 beside the default run."""


def collapsed(r2: float, rank: float) -> bool:
    return r2 < R2_MIN or rank < RANK_MIN


def diagnose(model, env, prof: ex.Profile, universe: protocols.Universe) -> dict:
    """Rank, pairwise distance and held-out velocity R² (the universe's probe) of one trained
    encoder."""
    Z_tr, y_tr = context_latents(model, env, prof.n_train, seed=0)
    Z_ev, y_ev = context_latents(model, env, prof.n_eval, seed=1)
    r2 = probes.linear_probe_r2(Z_tr, y_tr["v_now"], Z_ev, y_ev["v_now"], probe=universe.probe)
    rank = probes.effective_rank(Z_ev)
    return {"probe_r2": r2, "effective_rank": rank,
            "pairwise_distance": probes.mean_pairwise_distance(Z_ev[:300]),
            "latent_dim": int(Z_ev.shape[1]), "collapsed": collapsed(r2, rank)}


def _differs(cfg) -> dict:
    """The training settings of `cfg` that differ from `TrainConfig`'s defaults (model, target
    and seed aside): what the default LSTM-JEPA run of the dashboard actually trains with."""
    base = train.TrainConfig(model=cfg.model).to_dict()
    mine = cfg.to_dict()
    out = {k: v for k, v in mine.items()
           if k not in ("model", "target", "seed", "steps", "env", "uwm", "vector") and v != base[k]}
    out.update({f"vector.{k}": v for k, v in mine["vector"].items() if v != base["vector"][k]})
    return out


def plan(prof, seeds, universe) -> tuple[list, list, dict]:
    """The dashboard's, the sweep's and the LSTM protocol rows' runs (the rows only where the
    universe has them)."""
    seeds = list(seeds or prof.seeds)
    dash = [ex.base_config(prof, universe, model=m, seed=s, **DEFAULT) for m in ENCODERS for s in seeds]
    sweep = [ex.base_config(prof, universe, model="uwm", target="teacher", regulariser=r, seed=s)
             for r in REGULARISERS for s in seeds]
    lstm = {name: ex.base_config(prof, universe, model="lstm", seed=seeds[0], **{**DEFAULT, **o})
            for name, o in LSTM_PROTOCOLS.items() if universe.protocol_rows}
    return dash, sweep, lstm


def configs(prof, seeds, universe) -> list:
    dash, sweep, lstm = plan(prof, seeds, universe)
    return dash + sweep + list(lstm.values())


def compute(prof, seeds, universe, runner, data_dir) -> dict:
    seeds = list(seeds or prof.seeds)
    dash, sweep, lstm = plan(prof, seeds, universe)
    every = dash + sweep + list(lstm.values())
    runs = dict(zip(every, runner.train_many(every)))
    rows, sweep_rows = [], []
    for cfg in dash:
        model, rec = runs[cfg]
        rows.append({"model": cfg.model, "seed": cfg.seed, "parameters": rec["parameters"]["total"],
                     "final_loss": rec["final_loss"], **diagnose(model, cfg.env, prof, universe)})
    for cfg in sweep:
        model, rec = runs[cfg]
        d = diagnose(model, cfg.env, prof, universe)
        sweep_rows.append({"regulariser": cfg.regulariser, "seed": cfg.seed,
                           "final_loss": rec["final_loss"], **d})
    lstm_rows = []
    lstm_default = next(c for c in dash if c.model == "lstm" and c.seed == seeds[0])
    for name, cfg in lstm.items():
        model, rec = runs[cfg]
        # an override the universe's recipe already has trains the default run itself
        lstm_rows.append({"protocol": name, "seed": cfg.seed, "overrides": LSTM_PROTOCOLS[name],
                          "same_as_default": cfg == lstm_default,
                          "final_loss": rec["final_loss"], **diagnose(model, cfg.env, prof, universe)})
    return {"config": {"train": dash[0].to_dict(), "encoders": list(ENCODERS),
                       "lstm_protocols": LSTM_PROTOCOLS,
                       "lstm_default": {"vector_protocol": universe.vector_protocol,
                                        **_differs(lstm_default)},
                       "regularisers": list(REGULARISERS), "n_train": prof.n_train,
                       "n_eval": prof.n_eval, "probe": probes.settings(universe)["regression"],
                       "probe_target": "v_t (hidden velocity at the last context step)"},
            "seeds": seeds, "rule": COLLAPSE_RULE, "rows": rows, "sweep": sweep_rows,
            "lstm_protocols": lstm_rows,
            "checks": {"stop_gradient": stop_gradient_check(
                [runs[c][0] for c in dash if c.model == "uwm"], dash[0].env)}}
