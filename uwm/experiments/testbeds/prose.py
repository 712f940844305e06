"""Experiment 12 · testbeds (ours): its generated prose and table captions (every number from the data)."""
from __future__ import annotations

from ... import numbers, schemas, style
from ... import prose as shared
from ... import stats as ustats
from ...audit.rules import NO_DATA, PARTLY, REPRODUCED, SMOKE
from ...audit.rules_ours import OURS_WORDS
from ...plots import cond_label, label, lookup
from ...prose import bullets, join_and, profile_note, show_table  # noqa: F401  (the notebook's shared cells)
from . import plots

CAPTIONS = {
    "ours_fig_testbeds": "Every testbed's headline statistics beside the spring's, one row each, all four models "
                         "trained once per seed on the teacher target in the spring's default universe. Left: "
                         "held-out R² of the linear probe from the context latent to the unobserved state one step "
                         "after the window; middle: ΔR² = R²(teacher) − R²(blind) at k = 1, 3, 5, lower is "
                         "better; right: the indicator's accuracy on the target latents and on blind rollouts "
                         "under each action condition, dashed: the majority class of the evaluation set; "
                         "\"absent\": a condition the testbed does not have (CartPole has no \"do nothing\" "
                         "action); \"not run\": a model the spring's files do not have. The spring's statistics "
                         "are read from notebooks 03 (context probe), 04 (blind rollout of its action-free runs, "
                         "the LSTM-JEPA with its MLP predictor) and 05 (indicator of the teacher-forced UWM-JEPA), "
                         "each over the seeds of its own file. " + style.CAPTION_MEAN + " " + style.CAPTION_MEDIAN
                         + " Colour and marker name the model, the same in every figure.",
    "ours_table_testbeds_choices": "Protocol §13's open choices, made on the validation seeds' episodes before any "
                                   "model was trained: each candidate indicator label (and CartPole's termination "
                                   "rules, on the chosen label) with its class balance (share of label 1), the "
                                   "majority class's accuracy and the held-out accuracy of a logistic readout of the "
                                   "last observed token and of the last few tokens (the leakage the rule "
                                   "minimises); \"yes\": the choice the rule made.",
    "ours_table_testbeds_task": "The task without a model, on the indicator's evaluation episodes: the chosen "
                                "label, the action values, its class balance and leakage, and the share of labels "
                                "that change when the true actions are replaced under each condition (the same "
                                "random draws for both continuations); \"absent\": the condition does not exist "
                                "on the testbed. The spring's row is notebook 05's task diagnostics (its own "
                                "episodes; no last-tokens readout).",
    "ours_table_testbeds": "Per testbed and model: held-out context-probe R² and the indicator's accuracy on "
                           "the target latents and on blind rollouts under each action condition; mean [95 % "
                           "bootstrap interval] over {seeds} (the spring: over the seeds of its own files, the "
                           "indicator of notebook 05's teacher-forced UWM-JEPA); \"absent\": the condition does "
                           "not exist on the testbed; \"—\": not run there. Parameters: total count.",
    "ours_table_testbeds_rollout": "Blind rollout under the true actions, per testbed, model and horizon k: "
                                   "teacher and blind R² of the probe fitted on target latents, ΔR², top-1 "
                                   "retrieval of the predicted latent among the candidates and its no-predictor "
                                   "baseline (the context latent); mean [95 % bootstrap interval] over {seeds}. "
                                   "The spring's rows are notebook 04's action-free runs; \"—\": not run there.",
    "ours_table_testbeds_belief": "The ring walker against its exact posterior (the forward algorithm): held-out "
                                  "R² of the linear probe from each context latent to the posterior over the "
                                  "cells and to the posterior's Shannon entropy, the Spearman rank correlation of "
                                  "UWM-JEPA's reduced-state entropy S(ρ_S) with that entropy, and a logistic "
                                  "readout of the walker's cell from the latent beside the posterior itself "
                                  "(expected calibration error, log-loss; the posterior is the best any readout "
                                  "can do; descriptive, no rule); mean [95 % bootstrap interval] over {seeds}.",
    "ours_table_testbeds_fingerprints": "Regime fingerprints (protocol §11, not claims) of the context states on "
                                        "held-out episodes, per testbed and model: purity of the joint state ρ "
                                        "and of the reduced state ρ_S, Hilbert–Schmidt distance to the maximally "
                                        "mixed state I/D (UWM-JEPA only), and the effective rank of the context "
                                        "latents; mean [95 % bootstrap interval] over {seeds}.",
}
"""The captions of this experiment's tables and figures, by file name (`caption`)."""


caption = shared.captioner(CAPTIONS, plots)

FINDINGS = (("blind", "UWM-JEPA loses less under blind rollout than the tuned LSTM-JEPA", "delta-r2",
             "the blind-rollout advantage"),
            ("context", "UWM-JEPA's context latent is no worse than the tuned LSTM-JEPA's", "context-probe",
             "the context probe's parity"),
            ("binding", "UWM-JEPA binds the actions on the indicator", "indicator-uwm-cf", "action binding"))
"""The findings whose transfer the closing paragraph reads off the audit: (our claims' suffix,
what it says, the spring's claim on the same finding, its short name). The spring's are the
paper's claims with their own rules (notebook 10); `indicator-uwm-cf` is on the spring's
counterfactual-trained runs."""
RING_FINDINGS = (("entropy", "S(ρ_S) follows the exact posterior's entropy", "ours-belief-entropy",
                  "the entropy tracking"),
                 ("mean", "UWM-JEPA's latent carries the exact posterior better than the LSTM-JEPA's",
                  "ours-belief-mean", "the posterior decoding"))
"""The ring's belief claims and their spring counterparts (notebook 09)."""
TRANSFER_CLAIMS = tuple(dict.fromkeys(
    [s for _, _, s, _ in FINDINGS + RING_FINDINGS]
    + [f"ours-{t}-{f}" for t in plots.TESTBEDS for f, *_ in FINDINGS] + [f"ours-ring-{f}" for f, *_ in RING_FINDINGS]))
"""The claims `what_transfers` reads: the spring's, then every testbed's (`audit.claims(..., ids=...)`)."""
HIDDEN_NAMES = {("cartpole", "x_dot"): "the cart's velocity", ("cartpole", "theta_dot"): "the pole's angular velocity",
                ("pendulum", "theta_dot"): "the angular velocity"}
"""The state columns the probes read (`config.hidden`), by the names the prose gives them."""


def _fmt(v) -> str:
    return numbers.fmt(v)


def _mean(data, spring, t, m, key, *sub):
    v = plots.seed_values(data, spring, t, m, key, *sub)
    return None if v is None else float(v.mean())


def _iv(data, spring, t, m, key, *sub) -> str:
    v = plots.seed_values(data, spring, t, m, key, *sub)
    if v is None:
        return plots.MISSING
    return f"{_fmt(v.mean())} {ustats.format_interval(ustats.interval(v), _fmt)}".strip()


@schemas.guarded
def testbeds_intro(data: dict) -> str:
    """What each testbed is, as the data file records it: its alphabets, its "do nothing" action,
    what the probes read and the testbed its runs trained on."""
    out = []
    for t in plots.testbeds(data):
        tb = data["testbeds"][t]
        diag = tb.get("diagnostics") or {}
        acts = diag.get("action_values") or []
        a0 = diag.get("a0")
        hidden = lookup(data, "config", "hidden", t)
        read = (hidden if isinstance(hidden, str) else
                join_and(HIDDEN_NAMES.get((t, h), str(h).replace("_", " ")) for h in hidden or []))
        rule = plots.TERMINATION_NAMES.get(tb.get("training_testbed"))
        out.append(f"**{plots.testbed_name(t)}**: {diag.get('n_tokens', 1) - 1} observation tokens and a mask "
                   f"token; {len(acts)} actions ({plots.actions_text(acts)}), "
                   + (f"\"do nothing\" = {plots.actions_text([acts[a0]])}" if a0 is not None and acts else
                      "no \"do nothing\" action")
                   + f"; the probes read {read}"
                   + (f"; termination rule: {rule}" if rule and t == "cartpole" else "") + ".")
    return bullets(out)


def _rec(records, which, key) -> str:
    return _fmt(lookup(records, which, key))


@schemas.guarded
def choices_reading(data: dict) -> str:
    """The rule of protocol §13 with its settings from the data, and what it chose on each testbed."""
    cfg = data.get("config") or {}
    lo, hi = (cfg.get("balance") or [None, None])[:2]
    n_last = plots.last_tokens(data)
    seeds = ", ".join(str(s) for s in cfg.get("validation_seeds") or [])
    out = [f"The rule: among the candidates whose class balance lies in [{_fmt(lo)}, {_fmt(hi)}], the one whose "
           f"label the last {n_last} observed tokens predict least well (held-out logistic readout); a tie within "
           f"{_fmt(cfg.get('leakage_tie'))} goes to the one named first. Episodes: {cfg.get('n_validation', '?')} "
           f"per validation seed ({seeds}), pooled."]
    for t in plots.testbeds(data):
        tb = data["testbeds"][t]
        cands = tb.get("label_candidates") or {}
        chosen = tb.get("label")
        text = f"**{plots.testbed_name(t)}**: {plots.label_name(t, chosen)}"
        others = [c for c in cands if c != chosen]
        text += (f" (balance {_rec(cands, chosen, 'class_balance')}, last-{n_last}-token accuracy "
                 f"{_rec(cands, chosen, 'last_tokens_accuracy')})")
        if others:
            text += ", over " + join_and(f"{plots.label_name(t, c)} ({_rec(cands, c, 'class_balance')}, "
                                         f"{_rec(cands, c, 'last_tokens_accuracy')})" for c in others)
        rules = tb.get("termination_candidates") or {}
        if rules:
            pick = tb.get("training_testbed")
            name = plots.TERMINATION_NAMES
            text += (f"; termination {name.get(pick, pick)} (last-{n_last}-token accuracy "
                     f"{_rec(rules, pick, 'last_tokens_accuracy')}) over "
                     + join_and(f"{name.get(r, r)} ({_rec(rules, r, 'last_tokens_accuracy')})"
                                for r in rules if r != pick))
        out.append(text + ".")
    return bullets(out)


@schemas.guarded
def task_reading(data: dict, spring: dict | None = None) -> str:
    """Per testbed (the spring first, when given): does the chosen label need memory (the last
    tokens' accuracy against the majority class) and actions (the share of labels flipped)?"""
    spring = plots.spring_files(spring)
    conds = [c for c in plots.conditions(data) if c != "correct"]
    n_last = plots.last_tokens(data)
    out = []
    task = (spring.get("action_binding") or {}).get("task")
    if task:
        counts = task.get("class_counts") or []
        maj = max(counts) / sum(counts) if counts else None
        flips = task.get("oracle_flip_share") or {}
        out.append(f"**{plots.testbed_name(plots.SPRING)}**: the last token predicts the label with accuracy "
                   f"{_fmt(task.get('last_token_accuracy'))} against the majority class's {_fmt(maj)}; labels "
                   "flipped: " + ", ".join(f"{cond_label(c)} {_fmt(flips.get(c))}" for c in conds if c in flips) + ".")
    for t in plots.testbeds(data):
        diag = data["testbeds"][t].get("diagnostics") or {}
        leak = diag.get("leakage") or {}
        flips = diag.get("flip_share") or {}
        gap = (leak.get("last_tokens_accuracy") - leak.get("majority_accuracy")
               if leak.get("last_tokens_accuracy") is not None and leak.get("majority_accuracy") is not None else None)
        out.append(f"**{plots.testbed_name(t)}**: the last {n_last} tokens predict the label with accuracy "
                   f"{_fmt(leak.get('last_tokens_accuracy'))} (the last token alone {_fmt(leak.get('last_token_accuracy'))}) "
                   f"against the majority class's {_fmt(leak.get('majority_accuracy'))}, a margin of {_fmt(gap)}; "
                   "labels flipped: " + ", ".join(f"{cond_label(c)} {plots.ABSENT if flips.get(c) is None else _fmt(flips[c])}"
                                                  for c in conds) + ".")
    return bullets(out)


def _horizon_text(data, spring, t, m, ks) -> str:
    return "/".join(_fmt(_mean(data, spring, t, m, "delta_r2", k)) for k in ks)


@schemas.guarded
def results_reading(data: dict, spring: dict | None = None) -> str:
    """Per testbed (the spring first, from its files when given): UWM-JEPA against the tuned
    LSTM-JEPA on the context probe, the blind rollout's ΔR² and UWM-JEPA's indicator (means over seeds)."""
    spring = plots.spring_files(spring)
    ks = plots.horizons(data)
    conds = plots.conditions(data)
    out = []
    for t in plots.columns(data, spring):
        parts = []
        u, lstm = (_mean(data, spring, t, m, "context_r2") for m in ("uwm", "lstm"))
        if u is not None and lstm is not None:
            parts.append(f"context R² {_fmt(u)} against {_fmt(lstm)}")
        du = [_mean(data, spring, t, "uwm", "delta_r2", k) for k in ks]
        dl = [_mean(data, spring, t, "lstm", "delta_r2", k) for k in ks]
        if None not in du and None not in dl:
            smaller = [k for k, a, b in zip(ks, du, dl) if a < b]
            parts.append(f"ΔR² {_horizon_text(data, spring, t, 'uwm', ks)} against "
                         f"{_horizon_text(data, spring, t, 'lstm', ks)} at k = {'/'.join(ks)} (UWM-JEPA's smaller "
                         + (f"at k = {join_and(smaller)}" if smaller else "at none") + ")")
        acc = {c: _mean(data, spring, t, "uwm", "indicator", "conditions", c) for c in conds}
        if any(v is not None for v in acc.values()):
            maj = plots.majority(data, spring, t)
            parts.append("UWM-JEPA's indicator " + ", ".join(
                f"{cond_label(c)} {plots.ABSENT if v is None else _fmt(v)}" for c, v in acc.items())
                + (f" (majority class {_fmt(maj)})" if maj is not None else ""))
        if parts:
            out.append(f"**{plots.testbed_name(t)}** (UWM-JEPA against the tuned LSTM-JEPA, means over seeds): "
                       + "; ".join(parts) + ".")
    return bullets(out)


@schemas.guarded
def belief_reading(data: dict) -> str:
    """The ring's belief tests: each latent's R² of the exact posterior and of its entropy, UWM-JEPA's
    entropy Spearman, and the calibration of a readout of the cell beside the posterior's."""
    out = []
    for m in plots.models(data):
        post = plots.seed_values(data, {}, "ring", m, "belief", "posterior_r2")
        if post is None:
            continue
        text = f"{plots.model_name(m)}: R² of the exact posterior {_iv(data, {}, 'ring', m, 'belief', 'posterior_r2')}"
        if plots.seed_values(data, {}, "ring", m, "belief", "entropy_r2") is not None:
            text += f"; R² of the posterior's entropy {_iv(data, {}, 'ring', m, 'belief', 'entropy_r2')}"
        if plots.seed_values(data, {}, "ring", m, "belief", "entropy_spearman") is not None:
            text += (f"; Spearman of S(ρ_S) with the posterior's entropy "
                     f"{_iv(data, {}, 'ring', m, 'belief', 'entropy_spearman')}")
        if plots.seed_values(data, {}, "ring", m, "belief", "calibration", "readout_ece") is not None:
            text += (f"; a logistic readout of the cell has calibration error "
                     f"{_iv(data, {}, 'ring', m, 'belief', 'calibration', 'readout_ece')} against the posterior's "
                     f"{_iv(data, {}, 'ring', m, 'belief', 'calibration', 'posterior_ece')}")
        out.append(text + ".")
    return bullets(out) or "The data hold no belief tests on the ring."


@schemas.guarded
def fingerprints_reading(data: dict) -> str:
    """UWM-JEPA's fingerprints per testbed, and the effective rank of every model's latents."""
    out = []
    for t in plots.testbeds(data):
        fp = {key: _iv(data, {}, t, "uwm", "fingerprints", key) for key in plots.FINGERPRINTS}
        ranks = ", ".join(f"{label(m)} {_fmt(_mean(data, {}, t, m, 'fingerprints', 'effective_rank'))}"
                          for m in plots.models(data) if m != "uwm")
        out.append(f"**{plots.testbed_name(t)}**: UWM-JEPA's purity {fp['purity']} (reduced state "
                   f"{fp['reduced_purity']}), distance to I/D {fp['distance_to_mixed']}, effective rank "
                   f"{fp['effective_rank']}" + (f"; the vector latents' effective rank: {ranks}" if ranks else "") + ".")
    return bullets(out)


@schemas.guarded
def probe_note(data: dict) -> str:
    """The probes and readouts, the examples they see, the window and the retrieval's candidates."""
    cfg = data.get("config") or {}
    probe = cfg.get("probe") or {}
    parts = [f"{what} `{probe[key]}`" for key, what in (("regression", "regression probe"),
                                                        ("classification", "classification readout")) if probe.get(key)]
    out = ("Probes: " + "; ".join(parts) + " (features standardised before the penalised fit)" if parts else
           "Probe settings are not recorded in the data")
    out += (f"; fitted on {cfg.get('n_train', '?')} episodes and scored on {cfg.get('n_eval', '?')} others, all from "
            "evaluation seeds no run trained on; "
            f"context window {cfg.get('window', '?')} steps; the blind rollout starts at t = {cfg.get('t_now', '?')} "
            f"and the indicator reads t + {cfg.get('horizon', '?')}; top-1 retrieval among "
            f"{cfg.get('n_candidates', '?')} candidates (chance {_fmt(cfg.get('chance'))}).")
    return out


def _verdict(c: dict | None) -> str:
    if c is None:
        return NO_DATA
    v = c.get("verdict")
    return OURS_WORDS.get(v, v) if str(c.get("id", "")).startswith("ours-") else v


@schemas.guarded
def what_transfers(data: dict, claims: list) -> str:
    """Which findings transfer, read off the audit's verdicts (`claims`: `audit.claims(...,
    ids=TRANSFER_CLAIMS)`): per finding, the spring's verdict beside each testbed's, then the
    testbeds grouped by verdict. Nothing is judged here; a claim without data says so."""
    by = {c.get("id"): c for c in claims or []}
    target = lookup(data, "config", "train", "ring", "uwm", "target")
    lines, judged, transfer = [], False, {"every": [], "some": [], "none": []}
    every = plots.testbeds(data)
    for finding in FINDINGS + RING_FINDINGS:
        suffix, what, spring_id, short = finding
        tbs = every if finding in FINDINGS else [t for t in every if t == "ring"]
        verdicts = {t: _verdict(by.get(f"ours-{t}-{suffix}")) for t in tbs}
        groups: dict = {}
        for t, v in verdicts.items():
            groups.setdefault(v, []).append(plots.testbed_name(t))
        lines.append(f"**{what}.** The spring (`{spring_id}`): {_verdict(by.get(spring_id))}. "
                     + "; ".join(f"{join_and(ts)}: {v}" for v, ts in groups.items()) + ".")
        held = [v for v in verdicts.values() if v not in (NO_DATA, SMOKE)]
        judged |= bool(held)
        if held:
            holds = [v == OURS_WORDS[REPRODUCED] for v in held]
            some = any(holds) or any(v == OURS_WORDS[PARTLY] for v in held)
            transfer["every" if all(holds) else "some" if some else "none"].append(short)
    head = ("The audit's verdicts of our claims on the testbeds (protocol §13) beside the spring's claim on the "
            "same finding (the paper's claims and notebook 09's, each with its own rule; notebook 10)"
            + (f"; the testbeds' runs train on the {target} target" if target else "") + ".")
    if not judged:
        head += (" The audit judges none of the testbeds' claims on these data (a smoke profile, or a file "
                 "not there), so nothing is read off them yet.")
    said = {"every": "to every testbed it was judged on", "some": "to some (holds or partly there)",
            "none": "to none"}
    tail = ("\n\nWhat transfers, read off these verdicts: " + "; ".join(
        f"{said[k]}, {join_and(fs)}" for k, fs in transfer.items() if fs) + ".") if judged else ""
    return head + "\n\n" + bullets(lines) + tail


README_MARKERS = ("<!-- testbeds:start -->", "<!-- testbeds:end -->")
"""The README's block of one results line per testbed, written by notebook 12 from the committed data."""


@schemas.guarded
def readme_block(data: dict, claims: list) -> str:
    """One line per testbed for the README: UWM-JEPA's and the tuned LSTM-JEPA's headline numbers
    (context-probe R², ΔR² at the shortest horizon, indicator accuracy with the correct and the
    wrong actions; mean [95 % interval] over seeds) and our claims' verdicts there (`claims`:
    `audit.claims(..., ids=TRANSFER_CLAIMS)`)."""
    by = {c.get("id"): c for c in claims or []}
    k = plots.HORIZONS[0]
    lines = []
    for t in plots.testbeds(data):
        nums = "; ".join(
            f"{plots.model_name(m)}: context R² {_iv(data, {}, t, m, 'context_r2')}, ΔR² k={k} "
            f"{_iv(data, {}, t, m, 'delta_r2', k)}, indicator correct {_iv(data, {}, t, m, 'indicator', 'conditions', 'correct')}"
            f" / wrong {_iv(data, {}, t, m, 'indicator', 'conditions', 'wrong')}" for m in ("uwm", "lstm"))
        ids = [f"ours-{t}-{f}" for f, *_ in FINDINGS] + ([f"ours-ring-{f}" for f, *_ in RING_FINDINGS] if t == "ring" else [])
        verdicts = ", ".join(f"`{i}` {_verdict(by.get(i))}" for i in ids)
        lines.append(f"**{plots.testbed_name(t)}** — {nums}. Our claims: {verdicts}.")
    head = ("Generated by `notebooks/12_testbeds` from `data/testbeds.json`; do not edit by hand. The paper's core "
            "experiments on three more testbeds (protocol §13), one line each, on the "
            f"{len(data.get('seeds', []))} reporting seeds:")
    return head + "\n\n" + bullets(lines) + "\n"
