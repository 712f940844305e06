"""Experiment 01: the joint-state invariants of a trained predictor under 30-step blind rollout.

Unitary conjugation preserves the joint spectrum, purity and entropy exactly (paper eq. 6);
the reduced state's need not be preserved. We roll encoded contexts of the counterfactual-
trained UWM-JEPA (the model of notebook 05, same seeds: one training, two uses) 30 steps
under random actions, in complex64 and in complex128, and record per step the drift of every
invariant from step 0.
"""
from __future__ import annotations

import numpy as np
import torch

from ... import density as dm
from ... import experiments as ex
from ...env import sample_actions, trajectories
from ...evaluate import EVAL_SEED, encode

REQUIRED = ("rows", "config", "steps")
N_STEPS = 30


def _measured(rho):
    """The state handed to the invariants, in complex128: the rollout runs in its own dtype,
    but eigenvalues, purity and entropy are computed in double so that the drift measures the
    rollout's rounding, not that of a complex64 eigensolver."""
    return rho.to(torch.complex128)


def _trajectory(model, rho0, actions, dtype) -> dict:
    """Per-step invariants of ρ_k = U(a_{k−1})⋯U(a_0) ρ_0 (⋯)†, the rollout run in `dtype`."""
    H = model.predictor.hamiltonians().detach().to(dtype)
    U = dm.unitary(H, model.cfg.dt, upcast=dtype == torch.complex64)  # exact in either dtype
    # The encoder's A A† is Hermitian only to its float32 rounding, and which triangle carries the
    # error depends on the CPU's code path; the rollout's spectrum (eigvalsh reads one triangle)
    # would measure that asymmetry, not the predictor. Symmetrise, then renormalise, after the cast.
    rho = dm.hermitian(rho0.to(dtype))
    rho = rho / dm.trace(rho).real[..., None, None].to(dtype)
    start = _measured(rho)
    lam0 = dm.spectrum(start)
    p0, s0 = dm.purity(start), dm.von_neumann_entropy(start)
    rs0 = dm.partial_trace_env(start)
    out = {k: [] for k in ("spectrum_drift", "purity", "entropy", "purity_drift", "entropy_drift",
                           "hs_from_start", "reduced_purity", "reduced_entropy",
                           "reduced_hs_from_start", "trace_error", "min_eigenvalue",
                           "largest_eigenvalue")}
    for k in range(N_STEPS + 1):
        if k:
            Uk = U[torch.from_numpy(actions[:, k - 1])]
            rho = Uk @ rho @ Uk.mH  # the rollout itself stays in `dtype`
        r = _measured(rho)
        rs = dm.partial_trace_env(r)
        lam = dm.spectrum(r)
        row = {"spectrum_drift": (lam - lam0).abs().amax(-1), "purity": dm.purity(r),
               "entropy": dm.von_neumann_entropy(r),
               "purity_drift": (dm.purity(r) - p0).abs(),
               "entropy_drift": (dm.von_neumann_entropy(r) - s0).abs(),
               "hs_from_start": dm.hs_distance(r, start),
               "reduced_purity": dm.purity(rs), "reduced_entropy": dm.von_neumann_entropy(rs),
               "reduced_hs_from_start": dm.hs_distance(rs, rs0),
               "trace_error": (dm.trace(r).real - 1).abs(), "min_eigenvalue": lam[..., -1],
               "largest_eigenvalue": lam[..., 0]}
        for key, v in row.items():
            v = v.double().numpy()
            agg = v.min() if key == "min_eigenvalue" else (v.max() if "drift" in key or "error" in key else v.mean())
            out[key].append(float(agg))
    return out


def configs(prof, seeds, universe) -> list:
    """Notebook 05's UWM-JEPA runs (one training, two uses)."""
    return [ex.base_config(prof, universe, model="uwm", target="counterfactual", seed=s)
            for s in list(seeds or prof.seeds)]


def compute(prof, seeds, universe, runner, data_dir) -> dict:
    seeds = list(seeds or prof.seeds)
    cfgs = configs(prof, seeds, universe)
    runs = runner.train_many(cfgs)
    n = 64 if prof.name == "paper" else 16
    rows = []
    for cfg, (model, record) in zip(cfgs, runs):
        rng = np.random.default_rng(EVAL_SEED + 30 + cfg.seed)
        env = cfg.env
        b = trajectories(env, n, env.context_len, rng)
        with torch.no_grad():
            rho0 = encode(model, b.tokens, b.actions[:, : env.t_now])
            actions = sample_actions(rng, (n, N_STEPS))
            for name, dtype in (("complex64", torch.complex64), ("complex128", torch.complex128)):
                tr = _trajectory(model, rho0, actions, dtype)
                rows.append({"seed": cfg.seed, "dtype": name, "n_states": n,
                             "max_spectrum_drift": max(tr["spectrum_drift"]),
                             "max_purity_drift": max(tr["purity_drift"]),
                             "max_entropy_drift": max(tr["entropy_drift"]),
                             "h1_h0_ratio": record["h1_h0_ratio"], "per_step": tr})
    return {"config": {"train": cfgs[0].to_dict(), "n_states": n, "n_steps": N_STEPS,
                       "actions": "uniform random"},
            "seeds": seeds, "steps": list(range(N_STEPS + 1)), "rows": rows}

