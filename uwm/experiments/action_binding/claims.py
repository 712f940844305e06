"""Experiment 05 · action binding: its claims' rules, registered into the audit (`uwm.audit`)."""
from __future__ import annotations

from ... import authors
from ...audit.rules import (above_rate, accuracy, ALPHA, compare, Data, eval_size, Finding, finite_value, first_key,
    fmt, indicator_rows, majority_accuracy, mean_std, Missing, NOT_REPRODUCED, ORDER, Paper, PARTLY, pm,
    register_claim, REPRODUCED, same_order, seed_values, seeds_text, SHUFFLED, welch_p)


# ----------------------------------------------------------------------------- 05 action binding

def _ratios(D: Data) -> dict:
    """{protocol: {seed: ‖H1‖/‖H0‖}} of the UWM rows of action_binding.json."""
    out = {}
    for r in D.rows("action_binding"):
        v = r.get("h1_h0_ratio")
        if r.get("model", "uwm") == "uwm" and "protocol" in r:
            out.setdefault(str(r["protocol"]), {})[r.get("seed")] = finite_value(v, f"h1_h0_ratio of {r['protocol']}")
    return out


@register_claim("action-term", "counterfactual targets give an action term ‖H1‖/‖H0‖ comparable to the base "
                "dynamics and larger than under teacher forcing", "05_action_binding", evidence=("action_binding",),
                paper=(("counterfactual", "h1h0.counterfactual"), ("teacher-forced", "h1h0.teacher")))
def _action_term(D: Data, P: Paper) -> Finding:
    """Reproduced when the counterfactual-target ratio ‖H1‖/‖H0‖ is significantly above the
    teacher-forced one (one-sided Welch, p < 0.05) and of the paper's order of magnitude (within
    half a decade of the paper's counterfactual value, i.e. comparable to ‖H0‖). Partly when only
    one of the two holds. Not reproduced when neither holds."""
    rat = _ratios(D)
    if "counterfactual" not in rat or "teacher" not in rat:
        raise Missing("action_binding.json has no UWM rows with protocol counterfactual and teacher")
    cf, tf = rat["counterfactual"], rat["teacher"]
    p = welch_p(cf.values(), tf.values(), "greater")
    above = p is not None and p < ALPHA
    order = same_order(mean_std(cf.values())[0], P.num("h1h0.counterfactual"))
    verdict = REPRODUCED if above and order else PARTLY if above or order else NOT_REPRODUCED
    reason = "; ".join([f"counterfactual {'significantly' if above else 'not significantly'} above teacher-forced"
                        f" (p = {fmt(p)})", "of the paper's order" if order else "not of the paper's order"])
    ours = f"counterfactual {pm(cf.values())}; teacher-forced {pm(tf.values())}; one-sided Welch p = {fmt(p)}"
    seeds = sorted(set(cf) | set(tf))
    return Finding(verdict, f"{ours} ({seeds_text(seeds)})", reason,
                   {"counterfactual": mean_std(cf.values())[0], "teacher": mean_std(tf.values())[0], "welch_p": p},
                   seeds, [compare(P, "h1h0.counterfactual", cf), compare(P, "h1h0.teacher", tf)])


@register_claim("teacher-forced-inert",
                "teacher-forced training leaves the action term inert (‖H1‖/‖H0‖ near zero)",
                "05_action_binding", evidence=("action_binding",),
                paper=(("teacher-forced", "h1h0.teacher"), ("counterfactual", "h1h0.counterfactual")))
def _teacher_inert(D: Data, P: Paper) -> Finding:
    """Reproduced when the faithful teacher-forced protocol ("teacher") ends with a mean
    ‖H1‖/‖H0‖ at most a tenth of the counterfactual mean (an order of magnitude below) and
    significantly below it (one-sided Welch, p < 0.05). Partly when the faithful protocol is an
    order of magnitude below without significance, or only another teacher-forced variant (a
    protocol named teacher_*) is an order of magnitude below. Not reproduced when no teacher-forced
    protocol is."""
    rat = _ratios(D)
    if "counterfactual" not in rat or "teacher" not in rat:
        raise Missing("action_binding.json has no UWM rows with protocol counterfactual and teacher")
    cf = mean_std(rat["counterfactual"].values())[0]
    teach = {k: v for k, v in rat.items() if k == "teacher" or k.startswith("teacher")}
    inert = {k: mean_std(v.values())[0] <= cf / ORDER for k, v in teach.items()}
    p = welch_p(rat["teacher"].values(), rat["counterfactual"].values(), "less")
    sig = p is not None and p < ALPHA
    if inert["teacher"] and sig:
        verdict, reason = REPRODUCED, f"faithful teacher-forced ≤ a tenth of counterfactual (p = {fmt(p)})"
    elif inert["teacher"] or any(inert.values()):
        verdict = PARTLY
        reason = ("faithful teacher-forced an order below, not significantly" if inert["teacher"] else
                  "only variant(s) " + ", ".join(k for k, v in inert.items() if v) + " an order below")
    else:
        verdict, reason = NOT_REPRODUCED, "no teacher-forced protocol is an order of magnitude below counterfactual"
    ours = "; ".join(f"{k} {pm(v.values())}" for k, v in rat.items())
    others = [k for k in rat if k not in teach and k != "counterfactual"]
    if others:
        reason += f" (protocols not judged: {', '.join(others)})"
    seeds = sorted({s for v in rat.values() for s in v})
    return Finding(verdict, f"{ours} ({seeds_text(seeds)})", reason,
                   {k: mean_std(v.values())[0] for k, v in rat.items()}, seeds,
                   [compare(P, "h1h0.teacher", rat["teacher"])])


@register_claim("commutator", "H0 and H1 of the counterfactual-trained predictor do not commute", "05_action_binding",
                evidence=("action_binding",),
                paper=(("‖[H0,H1]‖/(‖H0‖‖H1‖) as printed; in the authors' records ‖[H0,H1]‖/(2‖H0‖‖H1‖) "
                        "(protocol §4):", "commutator"),))
def _commutator(D: Data, P: Paper) -> Finding:
    """Compared in the authors' convention: the paper's value is the mean of their records'
    comm_relative, ‖[H0,H1]‖/(2‖H0‖‖H1‖) (the factor inferred from their records,
    `uwm.authors.commutator_scale`), although it prints ‖[H0,H1]‖/(‖H0‖‖H1‖); our per-seed ratio
    ‖[H0,H1]‖_F/(‖H0‖_F‖H1‖_F) of the counterfactual-trained UWM is divided by that factor first.
    Reproduced when its mean is of the paper's order of magnitude (within half a decade). Partly
    when it is below that but above a tenth of the paper's value (clearly non-zero). Not
    reproduced when it is at most a tenth of the paper's value (H0 and H1 effectively commute)."""
    rows = D.rows("action_binding", protocol="counterfactual")
    ours = seed_values([r for r in rows if r.get("model", "uwm") == "uwm"], "commutator_ratio",
                       "counterfactual UWM rows")
    scale = _authors_commutator_scale()
    vals = {s: v / scale for s, v in ours.items()}  # the authors' convention: what the paper's value is in
    m, paper = mean_std(vals.values())[0], P.num("commutator")
    verdict = REPRODUCED if same_order(m, paper) else PARTLY if m > paper / ORDER else NOT_REPRODUCED
    reason = {REPRODUCED: "of the paper's order", PARTLY: "non-zero but below the paper's order",
              NOT_REPRODUCED: "at most a tenth of the paper's value"}[verdict]
    text = (f"‖[H0,H1]‖/({scale}‖H0‖‖H1‖) {pm(vals.values())}, the authors' convention; "
            f"‖[H0,H1]‖/(‖H0‖‖H1‖) {pm(ours.values())} ({seeds_text(vals)})")
    return Finding(verdict, text, reason,
                   {"mean": m, "mean_without_factor": mean_std(ours.values())[0], "factor": scale}, sorted(vals),
                   [compare(P, "commutator", vals, f"‖[H0,H1]‖/({scale}‖H0‖‖H1‖), UWM-JEPA-CF "
                                                   "(the authors' convention)")])


def _authors_commutator_scale() -> int:
    """The factor of the authors' commutator normalisation, inferred from their records. The
    records ship with the package: one that cannot be read is an error, never "no data"."""
    return authors.commutator_scale()


@register_claim("action-controls", "correct actions give the smallest HS distance to the counterfactual target; "
                "wrong, shuffled and negated actions increase it", "05_action_binding", evidence=("action_binding",),
                paper=tuple((k, f"hs.{k}") for k in ("correct", "reversed", "base", "wrong", "shuffled", "negated")))
def _action_controls(D: Data, P: Paper) -> Finding:
    """On UWM-JEPA-CF's action-control battery: reproduced when the mean HS distance under correct
    actions is below the mean under every other condition of Table 1 (reversed, base dynamics,
    wrong, shuffled, negated) and, on every seed, below wrong, shuffled and negated. Partly when
    correct is below wrong, shuffled and negated in the mean only. Not reproduced when it is not
    below all three in the mean."""
    rows = [r for r in D.rows("action_binding", "battery") if isinstance(r.get("hs_distance"), dict)]
    rows = [r for r in rows if r.get("model") == "uwm_cf"] or [r for r in rows if "cf" in str(r.get("model", ""))]
    if not rows:
        raise Missing("action_binding.json has no `battery` rows of uwm_cf with hs_distance")
    keys = {}
    for pk in ("correct", "reversed", "base", "wrong", "shuffled", "negated"):
        k = first_key(rows[0]["hs_distance"], SHUFFLED if pk == "shuffled" else (pk,))
        if k is not None:
            keys[pk] = k
    if "correct" not in keys or not all(k in keys for k in ("wrong", "shuffled", "negated")):
        raise Missing("action_binding.json battery lacks correct / wrong / shuffled / negated")
    vals = {pk: seed_values(rows, f"hs_distance.{k}", f"battery condition {k}") for pk, k in keys.items()}
    mean = {pk: mean_std(v.values())[0] for pk, v in vals.items()}
    strong = ("wrong", "shuffled", "negated")
    main = all(mean["correct"] < mean[k] for k in strong)
    smallest = (all(mean["correct"] < mean[k] for k in keys if k != "correct")
                and all(k in keys for k in ("reversed", "base")))
    per_seed = all(vals["correct"][s] < vals[k][s] for k in strong for s in vals["correct"] if s in vals[k])
    verdict = NOT_REPRODUCED if not main else REPRODUCED if smallest and per_seed else PARTLY
    reason = ("correct not below " + ", ".join(k for k in strong if mean["correct"] >= mean[k]) if not main else
              "; ".join(["correct below wrong, shuffled, negated",
                         "smallest of all conditions" if smallest else "not below reversed/base (or absent)",
                         "on every seed" if per_seed else "not on every seed"]))
    ours = ", ".join(f"{pk} {pm(v.values())}" for pk, v in vals.items())
    extra = [k for k in rows[0]["hs_distance"] if k not in keys.values()]
    if extra:
        ours += "; also " + ", ".join(f"{k} {pm(seed_values(rows, f'hs_distance.{k}', k).values())}" for k in extra)
    seeds = sorted(vals["correct"])
    return Finding(verdict, f"{ours} ({seeds_text(seeds)})", reason, {"mean": mean}, seeds,
                   [compare(P, f"hs.{pk}", v) for pk, v in vals.items()])


def _conditions_text(rows: list[dict]) -> tuple[str, dict]:
    vals = {}
    for pk in ("correct", "none", "shuffled", "wrong"):
        v = {r.get("seed"): accuracy(r, pk) for r in rows if accuracy(r, pk) is not None}
        if v:
            vals[pk] = v
    text = ", ".join(f"{'no-action' if pk == 'none' else pk} {pm(v.values())}" for pk, v in vals.items())
    return text, vals


@register_claim("indicator-uwm-cf", "UWM-JEPA-CF solves the hidden-velocity indicator above chance and degrades as "
                "actions are perturbed (correct > no-action > shuffled > wrong)", "05_action_binding",
                evidence=("action_binding",),
                paper=tuple((k, f"indicator.uwm_cf.{k}") for k in ("correct", "none", "shuffled", "wrong")))
def _indicator_uwm(D: Data, P: Paper) -> Finding:
    """Reproduced when UWM-JEPA-CF's blind-rollout accuracy with correct actions is significantly
    above the majority-class rate on every seed (one-sided binomial test), above its wrong-action
    accuracy on every seed, and the means keep the paper's order correct > no-action > shuffled >
    wrong. Partly when it is above the majority rate on some seeds, or on all without the action
    ordering. Not reproduced when it is above the majority rate on no seed."""
    rows = indicator_rows(D, "action_binding", "indicator", "uwm_cf")
    rows = [r for r in rows if accuracy(r, "correct") is not None]
    if not rows:
        raise Missing("action_binding.json has no `indicator` rows of uwm_cf with a correct-action accuracy")
    above = [above_rate(accuracy(r, "correct"), eval_size(r, D, "action_binding"),
                        majority_accuracy(r, "action_binding")) for r in rows]
    text, vals = _conditions_text(rows)
    sens = "wrong" in vals and all(vals["correct"][s] > vals["wrong"][s] for s in vals["correct"] if s in vals["wrong"])
    order_keys = [k for k in ("correct", "none", "shuffled", "wrong") if k in vals]
    means = [mean_std(vals[k].values())[0] for k in order_keys]
    ordered = len(order_keys) == 4 and all(a > b for a, b in zip(means, means[1:]))
    if not any(above):
        verdict = NOT_REPRODUCED
    elif all(above) and sens and ordered:
        verdict = REPRODUCED
    else:
        verdict = PARTLY
    reason = "; ".join([f"above the majority rate on {sum(above)} of {len(above)} seeds",
                        "correct > wrong on every seed" if sens else "correct not above wrong on every seed",
                        "order correct > no-action > shuffled > wrong" if ordered else "not in the paper's order"])
    majority = pm(majority_accuracy(r, "action_binding") for r in rows)
    seeds = sorted(vals["correct"])
    return Finding(verdict, f"{text}; majority rate {majority} ({seeds_text(seeds)})", reason,
                   {k: mean_std(v.values())[0] for k, v in vals.items()}, seeds,
                   [compare(P, f"indicator.uwm_cf.{k}", v) for k, v in vals.items()])


def _one_class(r: dict) -> bool | None:
    counts = [c.get("predicted_counts") for c in r["conditions"].values() if isinstance(c, dict)]
    if not counts or not all(isinstance(c, list) for c in counts):
        return None
    return all(min(c) == 0 for c in counts)


@register_claim("indicator-lstm-cf", "the parameter-matched LSTM-JEPA-CF stays at majority-class accuracy under every "
                "action condition, below UWM-JEPA-CF", "05_action_binding", evidence=("action_binding",),
                paper=(("every condition", "indicator.lstm_cf.correct"), ("class counts", "indicator.class0"),
               ("/", "indicator.class1"), ("predicted as class 0:", "indicator.lstm_cf.predicted_class0")))
def _indicator_lstm(D: Data, P: Paper) -> Finding:
    """A seed of LSTM-JEPA-CF "fails" when no action condition's accuracy is significantly above its
    majority-class rate (one-sided binomial test). Reproduced when every seed fails with all its
    predictions in one class under every condition, and UWM-JEPA-CF's mean correct-action accuracy
    is above LSTM-JEPA-CF's. Partly when UWM-JEPA-CF is above and some seeds fail, or all fail
    without the one-class collapse. Not reproduced when no seed fails or UWM-JEPA-CF is not above."""
    rows = [r for r in indicator_rows(D, "action_binding", "indicator", "lstm_cf")
            if accuracy(r, "correct") is not None]
    uwm = [r for r in indicator_rows(D, "action_binding", "indicator", "uwm_cf") if accuracy(r, "correct") is not None]
    if not rows or not uwm:
        raise Missing("action_binding.json has no `indicator` rows of lstm_cf and uwm_cf")
    fails = []
    for r in rows:
        n, rate = eval_size(r, D, "action_binding"), majority_accuracy(r, "action_binding")
        accs = [accuracy(r, pk) for pk in ("correct", "none", "shuffled", "wrong") if accuracy(r, pk) is not None]
        fails.append(not any(above_rate(a, n, rate) for a in accs))
    one = [_one_class(r) for r in rows]
    sep = mean_std(accuracy(r, "correct") for r in uwm)[0] > mean_std(accuracy(r, "correct") for r in rows)[0]
    if not any(fails) or not sep:
        verdict = NOT_REPRODUCED
    elif all(fails) and all(o is True for o in one):
        verdict = REPRODUCED
    else:
        verdict = PARTLY
    reason = "; ".join([f"fails on {sum(fails)} of {len(fails)} seeds",
                        "one-class on every seed" if all(o is True for o in one) else
                        "one-class unknown (no predicted_counts)" if any(o is None for o in one) else
                        f"one-class on {sum(bool(o) for o in one)} of {len(one)} seeds",
                        "UWM-CF above" if sep else "UWM-CF not above"])
    text, vals = _conditions_text(rows)
    majority = pm(majority_accuracy(r, "action_binding") for r in rows)
    counts = [r.get("class_counts") for r in rows if isinstance(r.get("class_counts"), list)]
    cc = f"; class counts {counts[0][0]}/{counts[0][1]}" if counts and len(counts[0]) == 2 else ""
    seeds = sorted(vals["correct"])
    return Finding(verdict, f"{text}; majority rate {majority}{cc} ({seeds_text(seeds)})", reason,
                   {k: mean_std(v.values())[0] for k, v in vals.items()}, seeds,
                   [compare(P, f"indicator.lstm_cf.{k}", v) for k, v in vals.items()])
