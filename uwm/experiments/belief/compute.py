"""Experiment `belief` (notebook 09, ours): is the latent a belief state? Each model's latent
against the exact posterior over (x, v).

The paper calls UWM-JEPA's latent a "belief state" and leaves calibrated posteriors outside
its claims. The spring is linear with Gaussian process noise and binned position tokens, so
the exact posterior given the tokens and actions comes from a grid filter
(`uwm.posterior`). On held-out action-free trajectories, for the action-free runs of
notebook 08 (UWM-JEPA with the paper's and the orbit-projected target, and the matched
LSTM-JEPA with each predictor), at the end of the context (k = 0) and along a blind rollout
(k = 1…5, the posterior then being the filter's prediction with no new token):

- how well the package's linear probe decodes the posterior mean of v, the posterior standard
  deviation of v, and (for reference) v itself;
- for UWM-JEPA, the Spearman correlation between the latent's entropy, joint S(ρ) and reduced
  S(ρ_S), and the posterior's entropy (that of its covariance, `posterior.moments`); a vector
  latent has no entropy, and its rows say so;
- calibration: a Gaussian readout (mean: the linear probe; log-variance: a ridge fit to the log
  squared residuals on a held-apart half of the training set) gives 90 % intervals for v; their
  coverage on held-out data, overall and within the thirds of the posterior's std. The exact
  posterior's own 90 % interval is scored the same way, as the filter's check on real data.

The evaluation sets are the same for every model and seed, so the posterior is computed once.
The rules of the claims are in docs/protocol.md §10, fixed before the runs.
"""
from __future__ import annotations

import logging

import numpy as np
import torch
from scipy import stats
from sklearn.linear_model import Ridge

from ... import density as dm
from ... import posterior, probes
from ...env import trajectories
from ...evaluate import EVAL_SEED, encode, latent
from ..predictors import compute as predictors

log = logging.getLogger(__name__)

REQUIRED = ("rows", "config", "posterior")
HORIZONS = (0, 1, 2, 3, 4, 5)
NOMINAL = 0.90
Z_90 = float(stats.norm.ppf(0.5 + NOMINAL / 2))
LOG_CHI2_MEAN = float(stats.chi2(1).expect(np.log))
"""E[log ε²] for ε ~ N(0, 1): log ε² underestimates log σ² by this much (≈ −1.27)."""
CHUNK = 250
"""Sequences filtered at a time (a 384 × 384 grid per sequence)."""
GRIDS = {"paper": posterior.Grid(), "smoke": posterior.Grid(nx=192, nv=192)}
"""The reference's grid per profile. The paper profile's 384 cells a side keep the covariance
entropy from falling along a blind rollout, which it cannot (det A = 1, Q ⪰ 0), on all but a
few sequences; 192 broke that on about a third. The smoke profile only proves the code runs."""
ENTROPY_TOL = 1e-6
"""Nats by which a sequence's covariance entropy may fall from one blind step to the next
(rounding) before the grid counts as unable to resolve it."""


def _sets(env, prof):
    """The training and held-out trajectories (action-free), the same for every model."""
    t, K = env.t_now, max(HORIZONS)
    out = []
    for split, n in (("train", prof.n_train), ("eval", prof.n_eval)):
        rng = np.random.default_rng(EVAL_SEED + 400 + (split == "eval"))
        out.append(trajectories(env, n, t + K + 1, rng, passive=True))
    return out


def exact_posterior(env, b, grid: posterior.Grid = posterior.Grid()) -> tuple[list[dict], dict]:
    """Posterior moments per horizon k = 0…5 for a batch of trajectories, the exact 90 %
    interval of v read off the posterior's marginal, and which sequences the grid could not
    resolve, by reason: `defect` at some horizon (`GridFilter.defects`), or a covariance
    entropy that falls along the blind rollout (`entropy_falls`), which the exact posterior's
    cannot."""
    t, K = env.t_now, max(HORIZONS)
    f = posterior.GridFilter(env, grid)
    per_k = [dict() for _ in HORIZONS]
    bad = np.zeros(len(b.tokens), bool)
    for lo in range(0, len(b.tokens), CHUNK):
        sl = slice(lo, lo + CHUNK)
        ps = f.filter(b.tokens[sl, : t + 1], b.actions[sl, :t], horizon=K,
                      future_actions=b.actions[sl, t : t + K])
        for k, p in zip(HORIZONS, ps):
            bad[sl] |= f.defects(p)
            with np.errstate(divide="ignore", invalid="ignore"):  # a defective sequence's moments are dropped below
                m = posterior.moments(p, f.grid)
            cdf = np.cumsum(p.sum(1), 1)  # the marginal of v, cell by cell
            m["v_lo"] = np.array([np.interp((1 - NOMINAL) / 2, c, f.grid.v) for c in cdf])
            m["v_hi"] = np.array([np.interp((1 + NOMINAL) / 2, c, f.grid.v) for c in cdf])
            for key, val in m.items():
                per_k[k].setdefault(key, []).append(val)
    per_k = [{key: np.concatenate(v) for key, v in d.items()} for d in per_k]
    with np.errstate(invalid="ignore"):  # a defect's entropy may be NaN: it is out already
        falls = np.any(np.diff([d["entropy"] for d in per_k], axis=0) < -ENTROPY_TOL, axis=0) & ~bad
    return per_k, {"defect": bad, "entropy_falls": falls}


def _keep(b, keep):
    """The trajectories of batch `b` where `keep` (a mask or a slice) picks them."""
    from dataclasses import replace

    return replace(b, tokens=b.tokens[keep], actions=b.actions[keep], x=b.x[keep], v=b.v[keep])


def _terciles(std: np.ndarray) -> np.ndarray:
    return np.digitize(std, np.quantile(std, [1 / 3, 2 / 3]))


def coverage(inside: np.ndarray, std: np.ndarray) -> dict:
    """Share of examples inside their interval, overall and per third of the posterior std."""
    third = _terciles(std)
    return {"all": float(inside.mean()),
            **{name: float(inside[third == i].mean()) for i, name in enumerate(("narrow", "middle", "wide"))}}


def gaussian_readout(Z_tr, v_tr, Z_ev, probe: str):
    """Mean and std of v from the latent: the probe fitted on one half of the training set, a
    log-variance ridge fitted on the other half's log squared residuals (bias-corrected)."""
    half = len(Z_tr) // 2
    fit = probes.ridge_probe(Z_tr[:half], v_tr[:half], probe=probe)
    resid = v_tr[half:] - fit.predict(Z_tr[half:])
    logvar = Ridge(alpha=1.0).fit(Z_tr[half:], np.log(resid**2 + 1e-12) - LOG_CHI2_MEAN)
    return fit.predict(Z_ev), np.exp(0.5 * logvar.predict(Z_ev))


@torch.no_grad()
def _states(model, b, env):
    t, K = env.t_now, max(HORIZONS)
    ctx = encode(model, b.tokens[:, : t + 1], b.actions[:, :t])
    return [ctx, *model.predict_steps(ctx, torch.from_numpy(b.actions[:, t : t + K]))]


@torch.no_grad()
def _entropies(model, state) -> dict:
    if model.kind != "uwm":
        return {"joint": None, "reduced": None}
    rho = state.to(torch.complex128)
    return {"joint": dm.von_neumann_entropy(rho).numpy(),
            "reduced": dm.von_neumann_entropy(dm.partial_trace_env(rho, model.cfg.d_env)).numpy()}


def _spearman(a, b) -> float | None:
    if a is None:
        return None
    r = stats.spearmanr(a, b).statistic
    return float(r) if np.isfinite(r) else None


def evaluate_run(model, env, sets, post, probe: str) -> dict:
    (tr, ev), (post_tr, post_ev) = sets, post
    t = env.t_now
    S_tr, S_ev = _states(model, tr, env), _states(model, ev, env)
    out = {key: {} for key in ("mean_v_r2", "std_v_r2", "v_r2", "entropy_spearman_joint",
                               "entropy_spearman_reduced", "coverage")}
    for k in HORIZONS:
        Z_tr, Z_ev = latent(model, S_tr[k]), latent(model, S_ev[k])
        pt, pe = post_tr[k], post_ev[k]
        v_tr, v_ev = tr.v[:, t + k], ev.v[:, t + k]
        out["mean_v_r2"][k] = probes.linear_probe_r2(Z_tr, pt["mean_v"], Z_ev, pe["mean_v"], probe=probe)
        out["std_v_r2"][k] = probes.linear_probe_r2(Z_tr, pt["std_v"], Z_ev, pe["std_v"], probe=probe)
        out["v_r2"][k] = probes.linear_probe_r2(Z_tr, v_tr, Z_ev, v_ev, probe=probe)
        ent = _entropies(model, S_ev[k])
        out["entropy_spearman_joint"][k] = _spearman(ent["joint"], pe["entropy"])
        out["entropy_spearman_reduced"][k] = _spearman(ent["reduced"], pe["entropy"])
        mu, sd = gaussian_readout(Z_tr, v_tr, Z_ev, probe)
        out["coverage"][k] = coverage(np.abs(v_ev - mu) <= Z_90 * sd, pe["std_v"])
    return {key: {str(k): v for k, v in d.items()} for key, d in out.items()}


def by_model(prof, seeds, universe) -> dict:
    """Notebook 08's action-free runs, by model (one training, two uses)."""
    return {m: cfgs for (m, target), cfgs in predictors.by_model(prof, seeds, universe).items()
            if target == "passive"}


def configs(prof, seeds, universe) -> list:
    return [c for cfgs in by_model(prof, seeds, universe).values() for c in cfgs]


SPLITS = ("train", "eval")


def parts(prof, seeds, universe) -> list[tuple[str, int]]:
    """The exact posterior in pieces of `CHUNK` sequences, (split, first sequence): the grid
    filter is most of this experiment's time and filters each sequence on its own, so
    `evaluate_all` spreads the pieces over its processes."""
    return [(split, lo) for split, n in zip(SPLITS, (prof.n_train, prof.n_eval)) for lo in range(0, n, CHUNK)]


def compute_part(prof, seeds, universe, runner, data_dir, part: tuple[str, int]) -> tuple:
    """Piece `part` of `parts`: `exact_posterior` of those sequences."""
    split, lo = part
    env = configs(prof, list(seeds or predictors.default_seeds(prof)), universe)[0].env
    b = _sets(env, prof)[SPLITS.index(split)]
    return exact_posterior(env, _keep(b, slice(lo, lo + CHUNK)), GRIDS[prof.name])


def _joined(pieces: list[tuple]) -> tuple[list[dict], dict]:
    """`exact_posterior` of a whole split from those of its pieces, in order: the same arrays,
    as the pieces are the chunks it filters one at a time (a batch of another size may round
    differently in the last bit: the moments are BLAS products over the batch)."""
    per_k = [{key: np.concatenate([m[k][key] for m, _ in pieces]) for key in pieces[0][0][k]}
             for k in range(len(HORIZONS))]
    return per_k, {r: np.concatenate([why[r] for _, why in pieces]) for r in pieces[0][1]}


def compute(prof, seeds, universe, runner, data_dir, *, done: dict | None = None) -> dict:
    """The posterior (its pieces in `done` already computed, by `compute_part`), then every
    model against it."""
    done = done or {}
    seeds = list(seeds or predictors.default_seeds(prof))  # notebook 08's runs
    plan = by_model(prof, seeds, universe)
    every = configs(prof, seeds, universe)
    runs = dict(zip(every, runner.train_many(every)))
    env = every[0].env
    sets = _sets(env, prof)
    log.info("belief: exact posteriors of %d sequences", sum(len(b.tokens) for b in sets))
    post, excluded, bads = [], {}, []
    grid = GRIDS[prof.name]
    for split, b in zip(SPLITS, sets):
        moments, why = _joined([done[(split, lo)] if (split, lo) in done
                                else exact_posterior(env, _keep(b, slice(lo, lo + CHUNK)), grid)
                                for lo in range(0, len(b.tokens), CHUNK)])
        bad = why["defect"] | why["entropy_falls"]
        bads.append(bad)
        # A sequence the grid cannot resolve has no reference posterior: it leaves the test for
        # every model alike, and the data file says how many, which and why.
        excluded[split] = {"n": int(bad.sum()), "of": int(len(bad)), "index": np.flatnonzero(bad).tolist(),
                           "by_reason": {r: int(v.sum()) for r, v in why.items()}}
        post.append([{key: v[~bad] for key, v in m.items()} for m in moments])
        if bad.any():
            log.warning("belief: %d of %d %s sequences excluded: the grid filter could not resolve their "
                        "posterior", bad.sum(), len(bad), split)
    sets = [_keep(b, ~bad) for b, bad in zip(sets, bads)]
    t = env.t_now
    ev, pe = sets[1], post[1]
    check = {str(k): {"coverage_90": coverage((ev.v[:, t + k] >= pe[k]["v_lo"]) & (ev.v[:, t + k] <= pe[k]["v_hi"]),
                                              pe[k]["std_v"]),
                      "mean_std_v": float(pe[k]["std_v"].mean()),
                      "mean_entropy": float(pe[k]["entropy"].mean()),
                      "posterior_mean_v_r2": float(1 - ((ev.v[:, t + k] - pe[k]["mean_v"]) ** 2).sum()
                                                   / ((ev.v[:, t + k] - ev.v[:, t + k].mean()) ** 2).sum())}
             for k in HORIZONS}
    rows = []
    for m, cfgs in plan.items():
        for cfg in cfgs:
            model, rec = runs[cfg]
            rows.append({"model": m, "seed": cfg.seed, "parameters": rec["parameters"]["total"],
                         "latent": "uwm" if model.kind == "uwm" else "vector",
                         **evaluate_run(model, env, sets, post, universe.probe)})
    return {"config": {"models": list(plan), "horizons": list(HORIZONS), "nominal": NOMINAL,
                       "n_train": prof.n_train, "n_eval": prof.n_eval,
                       "grid": {"nx": grid.nx, "nv": grid.nv, "x_max": grid.x_max, "v_max": grid.v_max},
                       "probe": probes.settings(universe)["regression"],
                       "train": plan["uwm"][0].to_dict(),
                       "entropy": "Spearman of S(ρ) / S(ρ_S) against ½ log((2πe)² det Σ_posterior)",
                       "excluded": {**excluded, "reason": "the grid filter could not resolve the sequence's "
                                    "posterior: border mass or a non-positive variance (defect, "
                                    "GridFilter.defects), or a covariance entropy that falls along the "
                                    "blind rollout (entropy_falls)"}},
            "seeds": seeds, "posterior": check, "rows": rows}
