"""Experiment 12: the paper's core experiments beyond the spring (protocol §13).

Three testbeds (`uwm.testbeds`): the ring walker, a hidden Markov chain whose belief is exact;
POPGym's position-only CartPole and position-only Pendulum. On each, UWM-JEPA, the tuned
LSTM-JEPA, the GRU and the orthogonal RNN are trained with the spring's default universe on the
ten reporting seeds: one run per model and seed, the teacher target (the representation-learning
run of notebooks 02 and 03), so the same trained model answers every question below.

Before any run, each testbed's open choices are made on the validation seeds by protocol §13's
rule (`validation_choices`: the indicator's hidden label, and CartPole's termination rule),
from the testbed's own episodes; no model is involved.

Per run, on held-out episodes from evaluation seeds shared by every model:
- **context probe**: a linear probe from the frozen context latent of a `WINDOW`-step window to
  the unobserved state one step later (`HIDDEN`, R² averaged over its columns);
- **blind rollout**: at k = 1, 3, 5 a probe fitted on target latents E_ξ(o≤t+k) of training
  episodes to the unobserved state at t+k, applied to the target latents (teacher R²) and to the
  blind predictions P_k(E_θ(o≤t), a_t…a_{t+k−1}) under the true actions (blind R²), ΔR² =
  teacher − blind; top-1 retrieval of each prediction among `n_candidates` targets;
- **indicator**: a logistic readout fitted on target latents E_ξ(o≤t+K) to the chosen label at
  t+K, applied to blind rollouts under the correct, no ("do nothing"; absent where a testbed has
  none), shuffled (within the batch) and wrong actions;
- **regime fingerprints** (UWM-JEPA): purity and distance to I/16 of the context states; the
  effective rank of every model's context latents;
- **on the ring**, against the exact posterior (the forward algorithm), notebook 09's tests:
  the posterior itself (held-out R² of a probe from the context latent to the posterior over the
  cells), its uncertainty (R² of a probe to its Shannon entropy; for UWM-JEPA the Spearman
  correlation of S(ρ_S) with that entropy) and calibration (a logistic readout of the cell from
  the latent beside the posterior: accuracy, log-loss, expected calibration error, KL).

Per testbed, without a model: the chosen label's class balance and leakage on the evaluation
episodes, and the share of labels the testbed flips when the true actions are replaced
(common random numbers: the same draws with and without the replacement).
"""
from __future__ import annotations

import functools

import numpy as np
import torch
from scipy import stats as sstats

from ... import density as dm
from ... import experiments as ex
from ... import probes, testbeds
from ...evaluate import EVAL_SEED, encode, latent, rollout
from ...profiles import VALIDATION_SEEDS
from ...testbeds import base

REQUIRED = ("rows", "config", "testbeds", "seeds")
TESTBEDS = ("ring", "cartpole", "pendulum")
"""The testbeds, in the order every table shows them (the spring comes first, from its own files)."""
MODELS = ("uwm", "lstm", "gru", "ortho")
"""UWM-JEPA, the tuned LSTM-JEPA, the GRU and the orthogonal RNN (protocol §13)."""
TRAINING = {"target": "teacher"}
"""One run per model and seed on each testbed: the teacher target (the observed future under the
true actions), the run notebooks 02 and 03 train on the spring; the universe gives the rest."""
WINDOW = 9
"""The context probe's window: the spring's (`context_probe.WINDOW`), 3 observed tokens."""
HORIZONS = (1, 3, 5)
"""Blind-rollout horizons (protocol §13)."""
T_NOW, K = base.T_NOW, base.HORIZON
def n_validation(prof) -> int:
    """Episodes per validation seed for the open choices, pooled over the three seeds: twice the
    probes' training set (paper: 2000; the smoke profile only proves the code runs)."""
    return 2 * prof.n_train
LABELS = {"ring": ("first_half",), "cartpole": ("theta_dot", "x_dot"), "pendulum": ("theta_dot",)}
"""The indicator's candidate labels at t+K, in protocol §13's order: the walker in the first half
of the ring; the sign of a hidden velocity (a state column)."""
HIDDEN = {"ring": "(cos, sin) of the walker's angle 2π·s/N", "cartpole": ("x_dot", "theta_dot"),
          "pendulum": ("theta_dot",)}
"""What the probes read on each testbed: its unobserved state (on the ring, the position on the
circle, whose observation is aliased)."""
TERMINATION = ("cartpole", "cartpole_reject")
"""CartPole's two termination rules as training testbeds, in the rule's order (`continue` first)."""


def hidden(name: str, ep: base.Episodes, step: int) -> np.ndarray:
    """(n, d) the unobserved quantity the probes read at `step` (`HIDDEN`)."""
    if name == "ring":
        angle = 2 * np.pi * ep.state[:, step, 0] / testbeds.get("ring").cfg.n_cells
        return np.stack([np.cos(angle), np.sin(angle)], 1)
    tb = testbeds.get(name)
    return ep.state[:, step, [tb.state_names.index(c) for c in HIDDEN[name]]]


def label(name: str, ep: base.Episodes, which: str, step: int) -> np.ndarray:
    """The 0/1 candidate label `which` (`LABELS`) at `step`."""
    if which == "first_half":
        return (ep.state[:, step, 0] < testbeds.get("ring").cfg.n_cells // 2).astype(np.int64)
    tb = testbeds.get(name)
    return (ep.state[:, step, tb.state_names.index(which)] > 0).astype(np.int64)


def _pooled(name: str, seeds, n: int, T: int) -> base.Episodes:
    eps = [testbeds.get(name).sample(n, T, np.random.default_rng(s)) for s in seeds]
    return base.Episodes(*(np.concatenate([getattr(e, f) for e in eps]) for f in
                           ("tokens", "actions", "state", "observed")))


@functools.lru_cache(maxsize=None)
def validation_choices(prof) -> dict:
    """Protocol §13's open choices, on the validation seeds' episodes (no model): per testbed the
    candidates' balance and leakage, the chosen label and the testbed the runs train on."""
    out = {}
    for name in TESTBEDS:
        ep = _pooled(name, VALIDATION_SEEDS, n_validation(prof), T_NOW + K + 1)
        tb = testbeds.get(name)
        cands = {c: base.leakage(tb, ep, label(name, ep, c, T_NOW + K)) for c in LABELS[name]}
        chosen = base.least_leaking(cands)
        entry = {"label_candidates": cands, "label": chosen, "training_testbed": name}
        if name == "cartpole":
            rules = {}
            for rule in TERMINATION:
                ep_r = _pooled(rule, VALIDATION_SEEDS, n_validation(prof), T_NOW + K + 1)
                rules[rule] = base.leakage(testbeds.get(rule), ep_r, label(rule, ep_r, chosen, T_NOW + K))
            entry["termination_candidates"] = rules
            entry["training_testbed"] = base.least_leaking(rules)
        out[name] = entry
    return out


def training_testbed(name: str, prof) -> str:
    """The testbed `name`'s runs train and are evaluated on (CartPole: its chosen termination)."""
    return validation_choices(prof)[name]["training_testbed"]


def _runs(prof, seeds, universe) -> list:
    return [(name, ex.base_config(prof, universe, model=m, seed=s, testbed=training_testbed(name, prof), **TRAINING))
            for name in TESTBEDS for m in MODELS for s in seeds]


def configs(prof, seeds, universe) -> list:
    return [c for _, c in _runs(prof, list(seeds or prof.seeds), universe)]


@functools.lru_cache(maxsize=64)
def episodes(name: str, prof, n: int, T: int, offset: int) -> base.Episodes:
    """Held-out episodes of the training testbed of `name`, from `EVAL_SEED + offset` (disjoint
    from every training stream, the same for every model and seed)."""
    return testbeds.get(training_testbed(name, prof)).sample(n, T, np.random.default_rng(EVAL_SEED + offset))


def _context(model, ep, t: int):
    return encode(model, ep.tokens[:, : t + 1], ep.actions[:, :t])


def _context_probe(model, name, prof, probe) -> float:
    w = WINDOW
    tr, ev = episodes(name, prof, prof.n_train, w + 1, 2), episodes(name, prof, prof.n_eval, w + 1, 3)
    Z_tr, Z_ev = (latent(model, _context(model, e, w - 1)) for e in (tr, ev))
    return probes.linear_probe_r2(Z_tr, hidden(name, tr, w), Z_ev, hidden(name, ev, w), probe=probe)


@torch.no_grad()
def _rollout_latents(model, name, ep):
    ctx = _context(model, ep, T_NOW)
    steps = model.predict_steps(ctx, torch.from_numpy(np.ascontiguousarray(ep.actions[:, T_NOW : T_NOW + K])))
    out = {"context": latent(model, ctx)}
    for k in HORIZONS:
        tgt = encode(model, ep.tokens[:, : T_NOW + k + 1], ep.actions[:, : T_NOW + k], target=True)
        out[k] = (latent(model, tgt), latent(model, steps[k - 1]), hidden(name, ep, T_NOW + k))
    return out


def _blind_rollout(model, name, prof, probe) -> dict:
    T = T_NOW + K + 1
    tr = _rollout_latents(model, name, episodes(name, prof, prof.n_train, T, 200))
    ev = _rollout_latents(model, name, episodes(name, prof, prof.n_eval, T, 201))
    res = {"teacher_r2": {}, "blind_r2": {}, "delta_r2": {}, "retrieval": {}, "retrieval_no_predictor": {}}
    n = prof.n_candidates
    for k in HORIZONS:
        fit = probes.ridge_probe(tr[k][0], tr[k][2], probe=probe)
        teacher, blind = probes.r2(fit, ev[k][0], ev[k][2]), probes.r2(fit, ev[k][1], ev[k][2])
        res["teacher_r2"][str(k)], res["blind_r2"][str(k)] = teacher, blind
        res["delta_r2"][str(k)] = teacher - blind
        res["retrieval"][str(k)] = probes.top1_retrieval(ev[k][1][:n], ev[k][0][:n])
        res["retrieval_no_predictor"][str(k)] = probes.top1_retrieval(ev["context"][:n], ev[k][0][:n])
    return res


def _indicator(model, name, prof, readout, which: str) -> dict:
    T = T_NOW + K + 1
    tr, ev = episodes(name, prof, prof.n_train, T, 400), episodes(name, prof, prof.n_eval, T, 401)
    y_tr, y_ev = label(name, tr, which, T_NOW + K), label(name, ev, which, T_NOW + K)
    tgt = lambda e: latent(model, encode(model, e.tokens, e.actions[:, : T_NOW + K], target=True))
    clf = probes.logistic_readout(tgt(tr), y_tr, readout=readout)
    ctx = _context(model, ev, T_NOW)
    tb = testbeds.get(training_testbed(name, prof))
    true_a = ev.actions[:, T_NOW : T_NOW + K]
    crng = np.random.default_rng(EVAL_SEED + 402)
    out = {"target": probes.readout_report(clf, tgt(ev), y_ev)["accuracy"], "conditions": {}}
    for c in base.CONDITIONS:
        a = base.perturbed_actions(c, true_a, crng, tb.n_actions, tb.a0)
        out["conditions"][c] = (None if a is None else
                                probes.readout_report(clf, latent(model, rollout(model, ctx, a)), y_ev)["accuracy"])
    return out


@torch.no_grad()
def _fingerprints(model, name, prof) -> dict:
    ev = episodes(name, prof, prof.n_eval, WINDOW + 1, 3)
    state = _context(model, ev, WINDOW - 1)
    out = {"effective_rank": probes.effective_rank(latent(model, state)), "latent_dim": int(model.latent_dim)
           if hasattr(model, "latent_dim") else None}
    if model.kind == "uwm":
        rho = _unit_trace(state)
        D = rho.shape[-1]
        out.update(purity=float(dm.purity(rho).mean()),
                   reduced_purity=float(dm.purity(dm.partial_trace_env(rho, model.cfg.d_env)).mean()),
                   distance_to_mixed=float(dm.hs_distance(rho, dm.maximally_mixed(rho.shape[:-2], rho.dtype, D)).mean()))
    return out


def _unit_trace(state) -> torch.Tensor:
    """UWM-JEPA's states in double precision with trace exactly 1 (spectra and purities)."""
    rho = state.to(torch.complex128)
    return rho / dm.trace(rho).real[..., None, None]


@functools.lru_cache(maxsize=8)
def _ring_posterior(prof, n: int, offset: int) -> tuple:
    """The ring's held-out episodes of `episodes(…, offset)` and the exact belief at t (the forward
    algorithm, `RingWalker.posterior`): the same for every model and seed, computed once."""
    ep = episodes("ring", prof, n, T_NOW + 1, offset)
    return ep, testbeds.get("ring").posterior(ep.tokens[:, : T_NOW + 1], ep.actions[:, :T_NOW])


@torch.no_grad()
def _belief(model, prof, probe, readout) -> dict:
    """The ring's exact posterior over the cells at t against the context latent."""
    (tr, p_tr), (ev, p_ev) = _ring_posterior(prof, prof.n_train, 500), _ring_posterior(prof, prof.n_eval, 501)
    s_tr, s_ev = _context(model, tr, T_NOW), _context(model, ev, T_NOW)
    Z_tr, Z_ev = latent(model, s_tr), latent(model, s_ev)
    H_tr, H_ev = _shannon(p_tr), _shannon(p_ev)
    out = {"posterior_r2": probes.linear_probe_r2(Z_tr, p_tr, Z_ev, p_ev, probe=probe),
           "entropy_r2": probes.linear_probe_r2(Z_tr, H_tr, Z_ev, H_ev, probe=probe),
           "calibration": _calibration(Z_tr, tr.state[:, T_NOW, 0], Z_ev, ev.state[:, T_NOW, 0], p_ev, readout)}
    if model.kind == "uwm":
        rho = _unit_trace(s_ev)
        S = dm.von_neumann_entropy(dm.partial_trace_env(rho, model.cfg.d_env)).numpy()
        out["entropy_spearman"] = float(sstats.spearmanr(S, H_ev).statistic)
    return out


def _shannon(p: np.ndarray) -> np.ndarray:
    return -(p * np.log(np.clip(p, 1e-300, None))).sum(1)


CALIBRATION_BINS = 10
"""Equal-width confidence bins of the expected calibration error."""


def _ece(prob: np.ndarray, cell: np.ndarray) -> float:
    """Expected calibration error of the most probable cell: Σ_b (n_b/n)·|accuracy_b − confidence_b|
    over `CALIBRATION_BINS` equal-width bins of the confidence."""
    conf, right = prob.max(1), prob.argmax(1) == cell
    bins = np.minimum((conf * CALIBRATION_BINS).astype(int), CALIBRATION_BINS - 1)
    return float(sum(abs(right[bins == b].mean() - conf[bins == b].mean()) * (bins == b).mean()
                     for b in np.unique(bins)))


def _calibration(Z_tr, s_tr, Z_ev, s_ev, p_ev, readout) -> dict:
    """A multinomial logistic readout of the walker's cell at t from the latent (the universe's
    readout, fitted on the training episodes), against the exact posterior on the same held-out
    episodes: accuracy, log-loss and expected calibration error of each, and the readout's mean
    KL divergence from the posterior. Descriptive: protocol §13 fixed no rule on them."""
    s_tr, s_ev = s_tr.astype(np.int64), s_ev.astype(np.int64)
    clf = probes.logistic_readout(Z_tr, s_tr, readout=readout)
    q = np.zeros_like(p_ev)
    q[:, clf.classes_] = clf.predict_proba(Z_ev)
    eps = 1e-12
    pick = lambda p: np.clip(p[np.arange(len(s_ev)), s_ev], eps, None)
    return {"readout_accuracy": float((q.argmax(1) == s_ev).mean()),
            "posterior_accuracy": float((p_ev.argmax(1) == s_ev).mean()),
            "readout_log_loss": float(-np.log(pick(q)).mean()), "posterior_log_loss": float(-np.log(pick(p_ev)).mean()),
            "readout_ece": _ece(q, s_ev), "posterior_ece": _ece(p_ev, s_ev),
            "kl_posterior_readout": float((p_ev * (np.log(np.clip(p_ev, eps, None)) - np.log(np.clip(q, eps, None)))).sum(1).mean())}


def evaluate_run(model, name: str, prof, universe) -> dict:
    choice = validation_choices(prof)[name]
    row = {"context_r2": _context_probe(model, name, prof, universe.probe),
           **_blind_rollout(model, name, prof, universe.probe),
           "indicator": _indicator(model, name, prof, universe.readout, choice["label"]),
           "fingerprints": _fingerprints(model, name, prof)}
    if name == "ring":
        row["belief"] = _belief(model, prof, universe.probe, universe.readout)
    return row


def task_diagnostics(name: str, prof) -> dict:
    """The chosen label's balance and leakage on the indicator's evaluation episodes, and the
    share of labels the testbed flips when the true actions are replaced (common random numbers)."""
    which = validation_choices(prof)[name]["label"]
    tb = testbeds.get(training_testbed(name, prof))
    ev = episodes(name, prof, prof.n_eval, T_NOW + K + 1, 401)
    true_a = ev.actions[:, T_NOW : T_NOW + K]
    base_lbl = label(name, tb.counterfactual(ev, T_NOW, true_a, np.random.default_rng(EVAL_SEED + 403)), which, T_NOW + K)
    crng = np.random.default_rng(EVAL_SEED + 404)
    flips = {}
    for c in base.CONDITIONS[1:]:
        a = base.perturbed_actions(c, true_a, crng, tb.n_actions, tb.a0)
        flips[c] = None if a is None else float(
            (label(name, tb.counterfactual(ev, T_NOW, a, np.random.default_rng(EVAL_SEED + 403)), which, T_NOW + K)
             != base_lbl).mean())
    return {"leakage": base.leakage(tb, ev, label(name, ev, which, T_NOW + K)), "flip_share": flips,
            "n_actions": tb.n_actions, "a0": tb.a0, "n_tokens": tb.n_tokens,
            "action_values": list(tb.alphabet.actions)}


def compute(prof, seeds, universe, runner, data_dir) -> dict:
    seeds = list(seeds or prof.seeds)
    runs = _runs(prof, seeds, universe)
    rows = []
    for (name, cfg), (model, rec) in zip(runs, runner.train_many([c for _, c in runs])):
        rows.append({"testbed": name, "model": cfg.model, "seed": cfg.seed,
                     "parameters": rec["parameters"]["total"], "final_loss": rec["final_loss"],
                     **evaluate_run(model, name, prof, universe)})
    first = {}  # per testbed and model, the config of its first seed (the others differ only in it)
    for name, cfg in runs:
        first.setdefault(name, {}).setdefault(cfg.model, cfg.to_dict())
    return {"config": {"train": first,
                       "models": list(MODELS), "window": WINDOW, "horizons": list(HORIZONS),
                       "t_now": T_NOW, "horizon": K, "n_train": prof.n_train, "n_eval": prof.n_eval,
                       "n_candidates": prof.n_candidates, "chance": 1 / prof.n_candidates,
                       "conditions": list(base.CONDITIONS), "validation_seeds": list(VALIDATION_SEEDS),
                       "n_validation": n_validation(prof), "balance": list(base.BALANCE),
                       "leakage_tie": base.LEAKAGE_TIE, "probe": probes.settings(universe),
                       "hidden": {n: (list(h) if isinstance(h, tuple) else h) for n, h in HIDDEN.items()}},
            "seeds": seeds,
            "testbeds": {n: {**validation_choices(prof)[n], "diagnostics": task_diagnostics(n, prof)} for n in TESTBEDS},
            "rows": rows}
