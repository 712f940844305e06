"""Markdown for the narrative cells that state numbers: every number comes from the data.

Each function takes the loaded data dict of one experiment (``experiments.load``) and returns
a Markdown string; notebooks display it with ``IPython.display.Markdown``. Means and stds are
computed here from the per-seed rows (sample std, ddof = 1), like the figures and tables
(``uwm.figures``). The paper's own numbers are quoted in the notebooks' prose and compared in
the audit (``uwm.audit``), not here.
"""
from __future__ import annotations

import inspect

import math

import numpy as np

from . import figures as F
from . import numbers, schemas

SMOKE_WARNING = "**Smoke profile: smoke-profile numbers prove only that the code runs.**"


# --------------------------------------------------------------------------- helpers

def _pm(values, digits: int = 3) -> str:
    text = numbers.pm(values, digits)
    return "n/a" if text == numbers.MISSING else text


def _mean(values) -> float:
    return F.mean_std(values)[0]


def _bullets(lines) -> str:
    return "\n".join(f"- {x}" for x in lines if x)


def _join(items) -> str:
    items = list(items)
    return ", ".join(items[:-1]) + f" and {items[-1]}" if len(items) > 1 else "".join(items)


def _steps(data) -> int | None:
    cfg = data.get("config") or {}
    for v in [cfg, *cfg.values()]:
        if isinstance(v, dict) and isinstance(v.get("steps"), int):
            return v["steps"]
    return None


def profile_note(data: dict) -> str:
    """Which profile, seeds and budget produced the data (a bold warning for smoke)."""
    prof = data.get("profile", "unknown")
    seeds = F._seeds(data)
    steps = _steps(data)
    cmd = (data.get("provenance") or {}).get("command")
    s = (f"Data: `{data.get('experiment', '?')}`, profile `{prof}`, seeds "
         f"{', '.join(str(x) for x in seeds)}" + (f", {steps} training steps" if steps else "")
         + (f" (`{cmd}`)." if cmd else "."))
    return f"{SMOKE_WARNING} {s}" if prof == "smoke" else s


def probe_note(data: dict) -> str:
    """Which probe / readout (and regularisation strength), on how many examples, predicting what."""
    cfg = data.get("config") or {}
    parts = []
    for key, what in (("probe", "regression probe"), ("readout", "classification readout")):
        if cfg.get(key):
            parts.append(f"{what} `{cfg[key]}`")
    out = ("Probes: " + "; ".join(parts) + " (features standardised before the penalised fit)"
           if parts else "Probe settings are not recorded in the data")
    if cfg.get("n_train") or cfg.get("n_eval"):
        out += f"; fitted on {cfg.get('n_train', '?')} examples, scored on {cfg.get('n_eval', '?')} held-out ones"
    if cfg.get("window"):
        out += f"; context window {cfg['window']} steps"
    if cfg.get("probe_target"):
        out += f"; target: {cfg['probe_target']}"
    return out + "."


def table(header, rows, caption: str = "") -> str:
    """A table builder's (header, rows) as a Markdown pipe table, for display in a notebook."""
    esc = [[str(c).replace("|", r"\|") for c in r] for r in [header, *rows]]
    out = [f"**{caption}**", ""] if caption else []
    out.append("| " + " | ".join(esc[0]) + " |")
    out.append("|" + "|".join("---" for _ in header) + "|")
    out += ["| " + " | ".join(r) + " |" for r in esc[1:]]
    return "\n".join(out)


_CAPTIONS = {
    "table_s1_invariants": "Invariant drift of a trained UWM-JEPA-CF predictor over {steps} blind steps: "
                           "max over {n} seeds, all states and steps, per dtype.",
    "table_collapse": "Collapse dashboard: held-out probe R² on v_t, covariance effective rank and mean "
                      "pairwise latent distance, mean ± std over {n} seeds; {rule}.",
    "table_s1_anticollapse": "Anti-collapse sweep on UWM-JEPA: held-out probe R² on v_t, mean ± std and "
                             "minimum over {n} seeds per regulariser; {rule}.",
    "table_context_probe": "Held-out linear probe R² on the next-step hidden velocity, frozen encoders, "
                           "mean ± std over {n} seeds, and parameter counts.",
    "table_context_diagnostics": "Context-probe diagnostics, mean ± std over {n} seeds: linear-probe R² of the "
                                 "trained and of the untrained (same seed, step 0) encoder on the next step's "
                                 "velocity, of the trained encoder on the current position and velocity, and of "
                                 "encoder-free one-hot codes of the last observed tokens (same examples).",
    "table3_delta_r2": "Blind-rollout information loss ΔR² = R²(teacher) − R²(blind), mean ± std over "
                       "{n} seeds; lower is better.",
    "table_blind_diagnostics": "Why the blind R² is low, mean ± std over {n} seeds: the target-fitted probe on blind "
                               "latents; a probe fitted on the blind latents themselves; for UWM-JEPA a probe fitted on "
                               "orbit-projected targets (σ's eigenvectors, ρ̂'s spectrum) on orbit targets and on blind "
                               "states, and the share of ‖ρ̂ − σ‖² that no unitary can remove (Theorem S1).",
    "table_blind_r2": "Teacher and blind R² of frozen (x, v) probes, ΔR², top-1 retrieval with its "
                      "no-predictor baseline and the mean blind↔target latent distance, mean ± std "
                      "over {n} seeds.",
    "table1_action_controls": "Action perturbation controls: HS distance of the final predicted state to "
                              "the correct counterfactual target, mean ± std over {n} seeds, and the "
                              "commutator ratio.",
    "table2_indicator": "Hidden-velocity indicator accuracy, mean ± std over {n} seeds: the readout on "
                        "target latents, then on blind rollouts under each action condition.",
    "table_indicator_all": "Indicator accuracy of every model and protocol variant in the data (variants "
                           "trained on fewer seeds say so in the seeds column), mean ± std over seeds.",
    "table_indicator_diagnostics": "Indicator diagnostics per model and condition: predicted-class counts "
                                   "per seed, mean |logit margin|, mean latent distance predicted ↔ "
                                   "target, true class counts and majority accuracy.",
    "table_target_latents": "Is the encoder alive? Readout accuracy on each model's own target latents, "
                            "their effective rank and spread, mean ± std over {n} seeds.",
    "table_task_diagnostics": "The task with the simulator as oracle: share of indicator labels that "
                              "change sign under each action perturbation, class balance and the "
                              "last-observed-token baseline.",
    "table_s2_lstm_cf_tuning": "LSTM-CF tuning: indicator readout on target latents and after blind "
                               "rollout per action condition, mean ± std over {n} seeds.",
    "table_s3_supervised_control": "Directly supervised recurrent control: indicator accuracy with correct "
                                   "and wrong actions, mean ± std over {n} seeds.",
    "table_full_state": "Full-state linear probe of (x, v) at t+K: R² on target and blind latents, per "
                        "component, and the blind velocity-sign accuracy, mean ± std over {n} seeds.",
}


def caption(name: str, data: dict) -> str:
    """The caption of table `name`, with the seed count (and rule, steps) from the data."""
    text = _CAPTIONS.get(name, "").format(n=len(F._seeds(data)), rule=data.get("rule", "collapse rule not recorded"),
                                          steps=(data.get("config") or {}).get("n_steps", "the"))
    if "mean ± std" in text:
        text += " In brackets: the 95 % bootstrap interval of the mean over seeds."
    if getattr(getattr(F, name, None), "paper_vs_all", False):  # a `figures.paper_vs_all` table
        text += " Each value column on the paper's seeds, then on all seeds of the data."
    return text


# ============================================================================ 01 invariants

def invariants_drift(data: dict) -> str:
    _, rows = F.table_s1_invariants(data)
    out = []
    n_states = (data.get("config") or {}).get("n_states", "?")
    n_steps = (data.get("config") or {}).get("n_steps", "?")
    for dtype, n, spec, pur, ent, trace, mineig, below in rows:
        out.append(f"`{dtype}`: largest drift over {n} seeds × {n_states} states × {n_steps} steps "
                   f"{spec} (spectrum), {pur} (purity), {ent} (entropy); trace error ≤ {trace}, "
                   f"smallest eigenvalue {mineig}; spectrum drift below the paper's "
                   f"{F.PAPER_DRIFT_BOUND:.1e}: {below}.")
    c64 = [r for r in data["rows"] if r.get("dtype") == "complex64"]
    if c64:
        worst = F._finite([r.get(k) for r in c64 for k in ("max_spectrum_drift", "max_purity_drift")]).max()
        ent = F._finite([r.get("max_entropy_drift") for r in c64]).max()
        eps = F._EPS["complex64"]
        out.append(f"In units of float32 machine ε ({eps:.1e}): the worst complex64 spectrum or purity "
                   f"drift is {worst / eps:.0f} ε, the worst entropy drift {ent / eps:.0f} ε (−λ log λ "
                   f"amplifies the round-off of eigenvalues near zero). The complex128 rows show how "
                   f"much of the drift is round-off rather than a non-unitary predictor.")
    return _bullets(out)


def _per_step(rows, key) -> list:
    return [v for r in rows for v in (F._get(r, "per_step", key) or [])]


def invariants_states(data: dict) -> str:
    ref = [r for r in data["rows"] if r.get("dtype") == "complex128"] or data["rows"]
    uwm = F._get(data, "config", "train", "uwm", default={}) or {}
    d = (uwm.get("d_sys") or 0) * (uwm.get("d_env") or 0)
    red_change = [max(abs(x - r["per_step"]["reduced_purity"][0]) for x in r["per_step"]["reduced_purity"])
                  for r in ref if F._get(r, "per_step", "reduced_purity")]
    hs_end = [r["per_step"]["hs_from_start"][-1] for r in ref if F._get(r, "per_step", "hs_from_start")]
    out = [f"Joint purity {_pm(_per_step(ref, 'purity'))} and entropy {_pm(_per_step(ref, 'entropy'))} (mean ± std over "
           f"seeds and steps of the per-step state means)"
           + (f"; the maximally mixed state has purity 1/{d} = {1 / d:.4f} and entropy "
              f"log {d} = {math.log(d):.3f}." if d else "."),
           f"The reduced state is not conserved: its purity moves by up to {_pm(red_change)} from "
           f"step 0 (per seed, max over steps), while the joint state ends {_pm(hs_end)} (HS) away "
           f"from where it started."]
    return _bullets(out)


def invariants_summary(data: dict) -> str:
    return "\n\n".join([profile_note(data), invariants_drift(data), invariants_states(data)])


# ============================================================================ 02 collapse

def collapse_dashboard(data: dict) -> str:
    r2_min, rank_min = F.collapse_thresholds(data)
    groups = F._groups(data["rows"], "model")
    out = []
    for m in F._order(groups):
        rs = groups[m]
        by_r2 = sum(F._num(r.get("probe_r2")) < r2_min for r in rs)
        by_rank = sum(F._num(r.get("effective_rank")) < rank_min for r in rs)
        k = sum(F._collapsed(r, r2_min, rank_min) for r in rs)
        out.append(f"{F.label(m)}: probe R² {_pm([r.get('probe_r2') for r in rs])}, effective rank "
                   f"{_pm([r.get('effective_rank') for r in rs], 2)}; {k}/{len(rs)} seeds fail the "
                   f"rule ({by_r2} by R² < {r2_min:g}, {by_rank} by rank < {rank_min:g}).")
    return _bullets(out)


def collapse_sweep(data: dict) -> str:
    r2_min, rank_min = F.collapse_thresholds(data)
    sweep = data.get("sweep") or []
    if not sweep:
        return "The data hold no anti-collapse sweep."
    groups = F._groups(sweep, "regulariser")
    clean = [g for g, rs in groups.items() if not any(F._collapsed(r, r2_min, rank_min) for r in rs)]
    worst = sweep[int(np.nanargmin([F._num(r.get("probe_r2")) for r in sweep]))]
    return _bullets([
        f"{len(clean)} of {len(groups)} regularisers keep every seed non-collapsed"
        + (f" ({', '.join(f'`{g}`' for g in clean)})." if clean else "."),
        f"Lowest seed: `{worst.get('regulariser')}` seed {worst.get('seed')}, probe R² "
        f"{F._num(worst.get('probe_r2')):.3f}.",
    ])


def collapse_summary(data: dict) -> str:
    return "\n\n".join([profile_note(data), "**Dashboard.**", collapse_dashboard(data),
                        "**Anti-collapse sweep.**", collapse_sweep(data)])


# ============================================================================ 03 context probe

def context_probe_summary(data: dict) -> str:
    return "\n\n".join([profile_note(data), context_probe_reading(data)])


def context_probe_reading(data: dict) -> str:
    groups = F._groups(data["rows"], "model")
    models = F._order(groups, F.CONTEXT_ORDER)
    means = {m: _mean([r.get("probe_r2") for r in groups[m]]) for m in models}
    ranking = sorted((m for m in models if not math.isnan(means[m])), key=means.get, reverse=True)
    t, p = F.welch_p(data)
    out = [f"{F.label(m)}: {_pm([r.get('probe_r2') for r in groups[m]])}" for m in models]
    if p is None:
        welch = "Welch test UWM vs LSTM: not computed (fewer than two seeds)."
    else:
        verdict = "not significant at 0.05" if p >= 0.05 else "significant at 0.05"
        welch = f"Welch test UWM vs LSTM: t = {t:.2f}, p = {F._fmt_p(p)} ({verdict})."
    out += [welch, "Ranking by mean R²: " + " > ".join(F.label(m) for m in ranking) + "."]
    return _bullets(out)


# ============================================================================ 04 blind rollout

def _blind(data, key, m, k):
    rs = [r for r in data["rows"] if r.get("model") == m]
    return [F._get(r, key, k) for r in rs]


def blind_retrieval(data: dict) -> str:
    groups = F._groups(data["rows"], "model")
    ks = F._horizons(data, "retrieval_horizons", "retrieval")
    n = F._get(data, "config", "n_candidates")
    chance = F._get(data, "config", "chance", default=(1 / n if n else math.nan))
    out = []
    for m in F._order(groups, F.BLIND_ORDER):
        cells = [f"k = {k}: {_pm(_blind(data, 'retrieval', m, k))} (no predictor "
                 f"{_pm(_blind(data, 'retrieval_no_predictor', m, k))})" for k in ks]
        out.append(f"{F.label(m)}: " + "; ".join(cells) + ".")
    out.append(f"Chance is 1/{n} = {chance:.3f}." if n else "")
    return _bullets(out)


def blind_delta(data: dict) -> str:
    groups = F._groups(data["rows"], "model")
    models = F._order(groups, F.BLIND_ORDER)
    ks = F._horizons(data, "horizons", "delta_r2")
    out = [f"{F.label(m)}: ΔR² " + ", ".join(f"{_pm(_blind(data, 'delta_r2', m, k))} (k = {k})" for k in ks)
           + "." for m in models]
    early = [k for k in ks if k in (1, 3)]
    if "uwm" in models and early:
        for other in (m for m in models if m != "uwm"):
            smaller = [k for k in early if _mean(_blind(data, "delta_r2", "uwm", k))
                       < _mean(_blind(data, "delta_r2", other, k))]
            out.append(f"UWM loses less than {F.label(other)} at k = {_join(str(k) for k in early)}: "
                       + ("yes at every one." if len(smaller) == len(early) else
                          f"only at k = {_join(str(k) for k in smaller)}." if smaller else "at none."))
    far = [k for k in ks if k >= F.EXTRAPOLATION_K]
    if far:
        out.append("Teacher R² at k ≥ " + str(F.EXTRAPOLATION_K) + ": " + "; ".join(
            f"{F.label(m)} " + ", ".join(f"{_pm(_blind(data, 'teacher_r2', m, k))} (k = {k})" for k in far)
            for m in models) + ".")
    return _bullets(out)


def blind_diagnostics(data: dict) -> str:
    """Per model, at the first and the trained horizon: target-fitted vs blind-fitted blind R²,
    and for UWM-JEPA the orbit-projected probe and the spectrum's share of the HS distance."""
    groups = F._groups(data["rows"], "model")
    ks = [k for k in F._horizons(data, "horizons", "delta_r2") if k in (1, 5)]
    out = []
    for m in F._order(groups, F.BLIND_ORDER):
        cells = []
        for k in ks:
            cell = (f"k = {k}: blind R² {_pm(_blind(data, 'blind_r2', m, k))} with the target-fitted probe, "
                    f"{_pm(_blind(data, 'blind_fit_r2', m, k))} with a probe fitted on blind latents")
            orbit = _blind(data, "orbit_blind_r2", m, k)
            if any(v is not None for v in orbit):
                share = [F.spectrum_share(r, k) for r in data["rows"] if r.get("model") == m]
                cell += (f", {_pm(orbit)} with the orbit-projected probe (which scores "
                         f"{_pm(_blind(data, 'orbit_teacher_r2', m, k))} on orbit targets); the spectrum is "
                         f"{_pm(share)} of ‖ρ̂ − σ‖²")
            cells.append(cell)
        if any(F._get(r, "blind_fit_r2") is not None for r in groups[m]):
            out.append(f"{F.label(m)}: " + "; ".join(cells) + ".")
    return _bullets(out) or "The data hold no blind-rollout diagnostics (re-run `make data-blind_rollout`)."


def blind_rollout_summary(data: dict) -> str:
    return "\n\n".join([profile_note(data), "**Retrieval.**", blind_retrieval(data),
                        "**Information loss.**", blind_delta(data),
                        "**Why the blind R² is low.**", blind_diagnostics(data)])


# ============================================================================ 05 action binding

def action_ratio(data: dict) -> str:
    groups = F._groups(data["rows"], "protocol")
    out = [f"{F.protocol_label(data, p, sep=', ')}: ‖H1‖/‖H0‖ = "
           f"{_pm([r.get('h1_h0_ratio') for r in groups[p]])} over {len(groups[p])} seeds "
           f"(H1 init scale {groups[p][0].get('h1_init_scale', '?')}, weight decay "
           f"{groups[p][0].get('weight_decay', '?')})." for p in F.protocols(data)]
    if "teacher" in groups and "counterfactual" in groups:
        tf = _mean([r.get("h1_h0_ratio") for r in groups["teacher"]])
        cf = _mean([r.get("h1_h0_ratio") for r in groups["counterfactual"]])
        out.append(f"Counterfactual / teacher-forced ratio of the means: {cf / tf:.2f}." if tf else "")
    return _bullets(out)


def action_battery(data: dict) -> str:
    groups = F._groups(data.get("battery", []), "model")
    conds = F._battery_conditions(data)
    out = []
    for m in F._order(groups):
        means = {c: _mean([F._get(r, "hs_distance", c) for r in groups[m]]) for c in conds}
        order = sorted((c for c in conds if not math.isnan(means[c])), key=means.get)
        if not order:
            continue
        smallest = "are" if order[0] == "correct" else "are not"
        out.append(f"{F.label(m)}: conditions from nearest to farthest: "
                   + " < ".join(F.cond_label(c) for c in order)
                   + f"; correct actions {smallest} the nearest (correct {means.get('correct', math.nan):.4f}, "
                   f"range {means[order[0]]:.4f}–{means[order[-1]]:.4f}); commutator ratio "
                   f"{_pm([r.get('commutator_ratio') for r in groups[m]], 2)}.")
    return _bullets(out) or "The data hold no action-control battery."


def _ordering(means: dict, chain) -> str:
    chain = [c for c in chain if c in means and not math.isnan(means[c])]
    ok = all(means[a] > means[b] for a, b in zip(chain, chain[1:]))
    return (" > ".join(F.cond_label(c) for c in chain) + (": holds" if ok else ": does not hold"))


def action_indicator(data: dict) -> str:
    groups = F._groups(data.get("indicator", []), "model")
    conds = F._indicator_columns(data)[1:]
    out = []
    for m in F._main_models(data):
        rs = groups[m]
        means = {c: _mean([F._get(r, "conditions", c, "accuracy") for r in rs]) for c in conds}
        line = (f"{F.label(m)}: " + ", ".join(f"{F.cond_label(c)} {_pm([F._get(r, 'conditions', c, 'accuracy') for r in rs])}"
                                              for c in conds) + ".")
        if "correct" in means and "wrong" in means:
            diff = [F._num(F._get(r, "conditions", "correct", "accuracy"))
                    - F._num(F._get(r, "conditions", "wrong", "accuracy")) for r in rs]
            line += f" Correct − wrong: {_pm(diff)}."
        line += (" Ordering " + _ordering(means, ("correct", "none", "shuffled_batch", "wrong")) + "; with "
                 "time-shuffled actions " + _ordering(means, ("correct", "none", "shuffled_time", "wrong")) + ".")
        one_class = sum(1 for r in rs for c in conds
                        if 0 in (F._get(r, "conditions", c, "predicted_counts") or [1, 1]))
        line += f" One-class predictions in {one_class} of {len(rs) * len(conds)} (seed, condition) pairs."
        out.append(line)
    maj = [r.get("majority_accuracy") for r in data.get("indicator", [])]
    out.append(f"Majority-class accuracy of the evaluation sets: {_pm(maj)}.")
    rest = [m for m in F._indicator_models(data) if m not in F._main_models(data)]
    if rest:
        out.append("Protocol variants (table `table_indicator_all`): " + "; ".join(
            f"{F.label(m)} correct {_pm([F._get(r, 'conditions', 'correct', 'accuracy') for r in groups[m]])}"
            for m in rest) + ".")
    return _bullets(out)


def action_diagnostics(data: dict) -> str:
    task = data.get("task") or {}
    out = []
    flips = task.get("oracle_flip_share") or {}
    if flips:
        out.append("With the simulator as oracle, replacing the true actions changes the label of "
                   + ", ".join(f"{100 * F._num(v):.1f}% ({F.cond_label(k)})" for k, v in flips.items())
                   + " of the examples: the accuracy a perfect model would lose under each perturbation.")
    cc = task.get("class_counts")
    if cc:
        out.append(f"Class balance {cc[0]}/{cc[1]} (majority {max(cc) / sum(cc):.3f}); a readout of the "
                   f"last observed token alone reaches {F._num(task.get('last_token_accuracy')):.3f}.")
    groups = F._groups(data.get("indicator", []), "model")
    conds = F._indicator_columns(data)[1:]
    for m in F._main_models(data):
        rs = groups[m]
        margin = [F._get(r, "conditions", c, "mean_abs_margin") for r in rs for c in conds]
        dist = [F._get(r, "conditions", c, "latent_distance_to_target") for r in rs for c in conds]
        spread = _mean([r.get("target_latent_spread") for r in rs])
        rel = _mean(dist) / spread if spread else math.nan
        out.append(f"{F.label(m)}: target-latent readout {_pm([F._get(r, 'target', 'accuracy') for r in rs])} "
                   f"(|margin| {_pm([F._get(r, 'target', 'mean_abs_margin') for r in rs], 2)}), target "
                   f"effective rank {_pm([r.get('target_effective_rank') for r in rs], 2)}; after blind "
                   f"rollout |margin| {_pm(margin, 2)} and predicted↔target distance {_pm(dist)}, "
                   f"{rel:.1f}× the target latents' own spread.")
    return _bullets(out)


def action_binding_summary(data: dict) -> str:
    return "\n\n".join([profile_note(data), "**Action term.**", action_ratio(data),
                        "**Action-control battery.**", action_battery(data),
                        "**Indicator.**", action_indicator(data),
                        "**Diagnostics.**", action_diagnostics(data)])


# ============================================================================ 06 ablations

def ablations_tuning(data: dict) -> str:
    groups = F._groups(data["rows"], ("hidden", "lr"))
    out = []
    for h, lr in F._tuning_configs(data):
        rs = groups[(h, lr)]
        one = sum(1 for r in rs for c in (r.get("conditions") or {}).values()
                  if 0 in (c.get("predicted_counts") or [1, 1]))
        n = sum(len(r.get("conditions") or {}) for r in rs)
        out.append(f"{F.tuning_label(h, lr)}: target {_pm([F._get(r, 'target', 'accuracy') for r in rs])}, "
                   f"blind correct {_pm([F._get(r, 'conditions', 'correct', 'accuracy') for r in rs])}, "
                   f"wrong {_pm([F._get(r, 'conditions', 'wrong', 'accuracy') for r in rs])} "
                   f"(majority {_pm([r.get('majority_accuracy') for r in rs])}); one-class predictions in "
                   f"{one} of {n} (seed, condition) pairs.")
    return _bullets(out)


def ablations_supervised(data: dict) -> str:
    _, rows = inspect.unwrap(F.table_s3_supervised_control)(data)  # all seeds only: not paper-matched
    return _bullets(f"{cfg}: correct {c}, wrong {w}, correct − wrong {d}." for cfg, _, c, w, d in rows) \
        or "The data hold no supervised control."


def ablations_full_state(data: dict) -> str:
    groups = F._groups(data.get("full_state") or [], "model")
    return _bullets(
        f"{F.label(m)}: mean R² target {_pm([r.get('target_mean_r2') for r in rs])}, blind "
        f"{_pm([r.get('blind_mean_r2') for r in rs])}; blind velocity-sign accuracy "
        f"{_pm([r.get('blind_velocity_sign_accuracy') for r in rs])}." for m, rs in groups.items()) \
        or "The data hold no full-state probe."


def ablations_summary(data: dict) -> str:
    return "\n\n".join([profile_note(data), "**LSTM-CF tuning.**", ablations_tuning(data),
                        "**Supervised control.**", ablations_supervised(data),
                        "**Full-state probe.**", ablations_full_state(data)])



# ----------------------------------------------------------------------------- 02: the LSTM search

def lstm_tuning_summary(data: dict) -> str:
    """What the search tried, what it chose, and against what."""
    cfg, ch = data["config"], data["chosen"]
    trials = data["trials"]
    authors = next(t for t in trials if t["number"] == 0)
    best = next(t for t in trials if t["number"] == ch["trial"])
    collapsed = sum(all(q["collapsed"] for q in t["per_seed"]) for t in trials)
    r = best["recipe"]
    return _bullets([
        f"Budget: {len(trials)} trials (TPE, {cfg['sampler']}); UWM-JEPA's settings were chosen from "
        f"{cfg['uwm_settings_count']} that this package records trying.",
        f"Objective, fixed before the search: {cfg['objective']}.",
        f"The authors' recipe (trial 0) scores {numbers.fmt(authors['value'])}: collapsed on "
        f"{sum(bool(q['collapsed']) for q in authors['per_seed'])} of {len(authors['per_seed'])} validation seeds. "
        f"{collapsed} of {len(trials)} trials collapse on every validation seed.",
        f"Best: trial {best['number']}, objective {numbers.fmt(best['value'])}: lr {F._sci(r['lr'], 2)}, "
        f"warm-up {r['warmup']}, τ {r['tau']} ({r['tau_schedule']}), anti-collapse {F._trial_label(best)}, "
        f"LayerNorm {'yes' if r['head_norm'] == 'layernorm' else 'no'}, {r['head_act'].upper()}, weight decay "
        f"{r['weight_decay']}, clipping {r['grad_clip'] or 'none'}.",
        f"Default vector protocol: **{ch['protocol']}** (the objective decides: tuned only if its best trial "
        f"beats the authors' recipe). The other protocol is mapped in notebook 07."])



def context_probe_protocols(data: dict, multiverse: dict | None = None) -> str:
    """The context probe under both vector protocols, on the multiverse's seeds: the default
    universe (this notebook's data) against the universe with the other vector protocol."""
    if not multiverse:
        return "The multiverse (`data/multiverse.json`) is not there yet: notebook 07 computes it."
    other = next((u for u in multiverse["universes"] if set(u["differs"]) == {"vector_protocol"}), None)
    if other is None or "context_probe" not in other["data"]:
        return "The multiverse maps no other vector protocol."
    seeds = multiverse["seeds"]
    here = multiverse["default"]["vector_protocol"]
    there = other["choices"]["vector_protocol"]
    lines = []
    for m in F._order(F._groups(data["rows"], "model")):
        a = [r["probe_r2"] for r in data["rows"] if r["model"] == m and r["seed"] in seeds]
        b = [r["probe_r2"] for r in other["data"]["context_probe"]["rows"] if r["model"] == m]
        lines.append(f"{F.label(m)}: {here} {_pm(a)}, {there} {_pm(b)}")
    return (f"Held-out probe R² on the seeds {', '.join(map(str, seeds))} under the **{here}** vector protocol "
            f"(the default) and the **{there}** one (UWM-JEPA's runs are the same in both):\n\n" + _bullets(lines))


# ----------------------------------------------------------------------------- 07: the multiverse

def protocol_validation_summary(data: dict) -> str:
    sc, ch = data["scores"], data["chosen"]
    return _bullets([f"Rule, fixed before the runs: {data['config']['rule']}.",
                     "Scores: " + ", ".join(f"{k} {numbers.fmt(v)}" for k, v in sc.items()) + ".",
                     f"Default filter tying: **{ch['filter_tying']}**."])


def multiverse_summary(claims: list[dict]) -> str:
    """Per mapped claim: where it holds, the universe nearest the paper's value and whether that
    universe is the default reading."""
    out = []
    for c in claims:
        h = c.get("holds_in")
        if not h:
            continue
        where = [u["label"] for u in h["universes"] if u["verdict"] == "reproduced"]
        line = f"`{c['id']}`: reproduced in {h['reproduced']} of {h['tried']} universes"
        line += f" ({_join(where)})" if where else ""
        ref = (c.get("interval") or {}).get("paper")
        stats = [u for u in h["universes"] if "mean" in u]
        if ref is not None and stats:
            near = min(stats, key=lambda u: abs(u["mean"] - ref))
            line += (f"; nearest the paper's {numbers.fmt(ref)}: {near['label']} ({numbers.fmt(near['mean'])}"
                     f"{', the default reading' if near['label'] == 'default' else ''})")
        out.append(line + ".")
    return _bullets(out) or "No claim is mapped: `data/multiverse.json` is absent."


def default_changes(claims: list[dict]) -> str:
    """The verdicts the validated defaults changed: each mapped claim in the default universe
    against the universes that keep the previous default of one validated axis."""
    out = []
    for c in claims:
        h = c.get("holds_in")
        if not h:
            continue
        d = next(u for u in h["universes"] if u["label"] == "default")
        for u in h["universes"]:
            if u["label"] in ("vector_protocol=authors", "vector_protocol=tuned") and u["verdict"] != d["verdict"]:
                out.append(f"`{c['id']}`: {u['verdict']} with {u['label']} → {d['verdict']} in the default universe")
    return _bullets(out) or "No mapped verdict differs between the two vector protocols."


# As in uwm.figures: text built from data refuses bad values instead of writing around them.
schemas.guard_module(globals())
