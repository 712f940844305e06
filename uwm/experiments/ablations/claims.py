"""Experiment 06 · ablations: its claims' rules, registered into the audit (`uwm.audit`)."""
from __future__ import annotations

import math

from ...audit.rules import (above_rate, accuracy, all_or_none, compare, Data, dig, eval_size, Finding,
    indicator_rows, majority_accuracy, mean_std, Missing, MissingKey, NOT_REPRODUCED, optional_value, Paper, PARTLY,
    pm, register_claim, REPRODUCED, seed_values, seeds_text, verdict_all_some)


# ----------------------------------------------------------------------------- 06 ablations

@register_claim("lstm-cf-tuning", "no LSTM-CF configuration (hidden size, learning rate) yields a stable "
                "action-sensitive blind rollout, even where its target latents are decodable", "06_ablations",
                evidence=("ablations",), paper=(("blind correct", "lstm_cf_tuning.blind_correct_range"),
                                        ("h=63 target", "lstm_cf_tuning.h63.target")))
def _lstm_tuning(D: Data, P: Paper) -> Finding:
    """A configuration "solves" the task blind when, on every seed, its correct-action accuracy is
    significantly above the majority-class rate (one-sided binomial test) and above its wrong-action
    accuracy. Reproduced when no configuration solves it, some configuration has target-latent
    accuracy significantly above the majority rate on every seed while its blind correct-action
    accuracy is not on most seeds (the paper's h = 63 pattern), and every configuration of Table S2
    is in the data. Partly when no configuration solves it but the rest fails. Not reproduced when
    some configuration solves it."""
    rows = [r for r in indicator_rows(D, "ablations", "rows") if "hidden" in r and accuracy(r, "correct") is not None]
    if not rows:
        raise Missing("ablations.json has no tuning `rows` with hidden and conditions")
    by = {}
    for r in rows:
        by.setdefault((r["hidden"], r.get("lr")), []).append(r)
    solves, pattern, parts = [], [], []
    for (h, lr), rs in sorted(by.items(), key=lambda kv: (kv[0][0], kv[0][1] or 0)):
        n = [eval_size(r, D, "ablations") for r in rs]
        rate = [majority_accuracy(r, "ablations") for r in rs]
        blind_ok = [above_rate(accuracy(r, "correct"), ni, ri) for r, ni, ri in zip(rs, n, rate)]
        sens = [accuracy(r, "wrong") is not None and accuracy(r, "correct") > accuracy(r, "wrong") for r in rs]
        tgt = all_or_none([optional_value(dig(r, "target.accuracy"), "target.accuracy") for r in rs], "target.accuracy")
        tgt_ok = [isinstance(t, (int, float)) and above_rate(t, ni, ri) for t, ni, ri in zip(tgt, n, rate)]
        if all(b and s for b, s in zip(blind_ok, sens)):
            solves.append(f"h={h}")
        if all(tgt_ok) and 2 * sum(blind_ok) < len(rs):
            pattern.append(f"h={h}")
        tgt_num = [t for t in tgt if isinstance(t, (int, float))]
        tgt_text = pm(tgt_num) if tgt_num else "—"
        parts.append(f"h={h}, lr {lr}: target {tgt_text}, correct {pm(accuracy(r, 'correct') for r in rs)}")
    wanted = {(P.row(pid).get("hidden"), P.row(pid).get("lr")) for pid in P.rows
              if pid.startswith("lstm_cf_tuning.h") and pid.endswith(".target")}
    have = {(h, lr) for h, lr in by}
    absent = [f"h={h}" for h, lr in sorted(wanted) if not any(h == h2 and lr2 is not None and math.isclose(lr, lr2)
                                                              for h2, lr2 in have)]
    if solves:
        verdict, reason = NOT_REPRODUCED, f"{', '.join(solves)} solve(s) the task blind"
    else:
        verdict = REPRODUCED if pattern and not absent else PARTLY
        reason = "; ".join(x for x in ["no configuration solves the task blind",
                                       f"target decodable, blind not: {', '.join(pattern)}" if pattern else
                                       "no configuration shows target decodable / blind failing",
                                       f"absent: {', '.join(absent)}" if absent else ""] if x)
    seeds = sorted({r.get("seed") for r in rows})
    comparison = []
    for (h, lr), rs in by.items():
        for col in ("target", "correct", "wrong", "none", "shuffled"):
            pid = f"lstm_cf_tuning.h{h}.{col}"
            v = [optional_value(dig(r, "target.accuracy"), "target.accuracy") if col == "target" else accuracy(r, col)
                 for r in rs]
            v = [x for x in all_or_none(v, f"{col} accuracy") if x is not None]
            if pid in P.rows and v:
                comparison.append(compare(P, pid, v))
    return Finding(verdict, "; ".join(parts) + f" ({seeds_text(seeds)})", reason,
                   {"solves": solves, "target_decodable_blind_failing": pattern}, seeds, comparison)


@register_claim("supervised-control", "a directly supervised recurrent model solves the indicator and is "
                "action-sensitive at every hidden size", "06_ablations", evidence=("ablations",),
                paper=tuple((f"h={h} {c}", f"supervised.h{h}.{c}") for h in (12, 63, 255)
                            for c in ("correct", "wrong")))
def _supervised(D: Data, P: Paper) -> Finding:
    """A hidden size "solves" the task when, on every seed, its correct-action accuracy is
    significantly above the majority-class rate (one-sided binomial test) and above its
    wrong-action accuracy. Reproduced when every hidden size of Table S3 solves it. Partly when
    some do. Not reproduced when none does. The majority rate is the row's own when recorded,
    else the indicator task's rate from the LSTM-CF tuning rows of the same seed (same simulator
    and label)."""
    rows = [r for r in D.rows("ablations", "supervised")
            if "hidden" in r and isinstance(r.get("correct"), (int, float))]
    if not rows:
        raise Missing("ablations.json has no `supervised` rows with hidden and correct")
    n = dig(D.get("ablations"), "config.n_eval")
    if not isinstance(n, int):
        raise MissingKey("ablations.json has no config.n_eval")
    tuning = {r.get("seed"): optional_value(r.get("majority_accuracy"), "majority_accuracy")
              for r in D.rows("ablations", "rows") if r.get("majority_accuracy") is not None}
    by = {}
    for r in rows:
        by.setdefault(r["hidden"], []).append(r)
    ok, parts = [], []
    for h, rs in sorted(by.items()):
        good = True
        for r in rs:
            rate = r.get("majority_accuracy", tuning.get(r.get("seed")))
            if not isinstance(rate, (int, float)):
                raise MissingKey("ablations.json gives no majority-class rate for the supervised control")
            sens = isinstance(r.get("wrong"), (int, float)) and r["correct"] > r["wrong"]
            good &= above_rate(r["correct"], n, rate) and sens
        ok.append(good)
        wrong = [x for x in all_or_none([optional_value(r.get("wrong"), "wrong") for r in rs], "wrong")
                 if x is not None]
        parts.append(f"h={h}: correct {pm(r['correct'] for r in rs)}, wrong {pm(wrong) if wrong else '—'}")
    wanted = sorted({P.row(pid).get("hidden") for pid in P.rows if pid.startswith("supervised.h")})
    absent = [h for h in wanted if h not in by]
    verdict = verdict_all_some(sum(ok), len(ok))
    if verdict == REPRODUCED and absent:
        verdict = PARTLY
    reason = f"{sum(ok)} of {len(ok)} hidden sizes solve it action-sensitively" + (
        f"; absent: {', '.join(f'h={h}' for h in absent)}" if absent else "")
    if not any("majority_accuracy" in r for r in rows):
        reason += " (majority rate taken from the tuning rows)"
    seeds = sorted({r.get("seed") for r in rows})
    comparison = [compare(P, f"supervised.h{h}.{c}", [r[c] for r in rs if isinstance(r.get(c), (int, float))])
                  for h, rs in sorted(by.items()) for c in ("correct", "wrong") if f"supervised.h{h}.{c}" in P.rows]
    return Finding(verdict, "; ".join(parts) + f" ({seeds_text(seeds)})", reason, {}, seeds, comparison)


@register_claim("full-state-probe", "on a full-state probe the separation appears after blind rollout: UWM-JEPA-CF "
                "keeps the velocity sign, LSTM-CF loses it although its target latents are decodable", "06_ablations",
                evidence=("ablations",),
                paper=(("UWM-CF blind R²", "full_state.uwm_cf.blind_mean_r2"),
               ("sign", "full_state.uwm_cf.blind_velocity_sign"),
               ("LSTM-CF h=63 target R²", "full_state.lstm_cf_h63.target_mean_r2"),
               ("blind sign", "full_state.lstm_cf_h63.blind_velocity_sign")))
def _full_state(D: Data, P: Paper) -> Finding:
    """Reproduced when UWM-JEPA-CF's mean blind velocity-sign accuracy is above every LSTM-CF
    variant's, its mean blind full-state R² is positive, and LSTM-CF (h = 63 where present, else
    the matched one) loses more mean R² from target to blind latents than UWM-JEPA-CF does.
    Partly when the sign accuracy is above but the rest fails. Not reproduced when it is not above."""
    rows = [r for r in D.rows("ablations", "full_state") if "model" in r]
    by = {}
    for r in rows:
        by.setdefault(r["model"], []).append(r)
    lstms = sorted(m for m in by if m.startswith("lstm_cf"))
    if "uwm_cf" not in by or not lstms:
        raise Missing("ablations.json has no `full_state` rows for uwm_cf and an lstm_cf variant")
    g = {m: {k: seed_values(rs, k, f"full_state rows of {m}") for k in
             ("target_mean_r2", "blind_mean_r2", "blind_velocity_sign_accuracy")} for m, rs in by.items()}
    mean = {m: {k: mean_std(v.values())[0] for k, v in d.items()} for m, d in g.items()}
    sign = all(mean["uwm_cf"]["blind_velocity_sign_accuracy"] > mean[m]["blind_velocity_sign_accuracy"] for m in lstms)
    positive = mean["uwm_cf"]["blind_mean_r2"] > 0
    ref = "lstm_cf_h63" if "lstm_cf_h63" in mean else lstms[0]
    gap = {m: mean[m]["target_mean_r2"] - mean[m]["blind_mean_r2"] for m in mean}
    loses_more = gap[ref] > gap["uwm_cf"]
    verdict = NOT_REPRODUCED if not sign else REPRODUCED if positive and loses_more else PARTLY
    reason = "; ".join([("UWM-CF blind sign above " if sign else "UWM-CF blind sign not above ") + ", ".join(lstms),
                        "blind R² positive" if positive else "blind R² not positive",
                        f"{ref} loses more from target to blind" if loses_more else f"{ref} does not lose more"])
    ours = "; ".join(f"{m}: target R² {pm(d['target_mean_r2'].values())}, "
                     f"blind R² {pm(d['blind_mean_r2'].values())}, "
                     f"blind sign {pm(d['blind_velocity_sign_accuracy'].values())}" for m, d in g.items())
    seeds = sorted({r.get("seed") for r in rows})
    comparison = [compare(P, "full_state.uwm_cf.blind_mean_r2", g["uwm_cf"]["blind_mean_r2"]),
                  compare(P, "full_state.uwm_cf.blind_velocity_sign", g["uwm_cf"]["blind_velocity_sign_accuracy"])]
    if "lstm_cf_h63" in g:
        h63 = g["lstm_cf_h63"]
        comparison += [compare(P, "full_state.lstm_cf_h63.target_mean_r2", h63["target_mean_r2"]),
                       compare(P, "full_state.lstm_cf_h63.blind_velocity_sign", h63["blind_velocity_sign_accuracy"])]
    return Finding(verdict, f"{ours} ({seeds_text(seeds)})", reason, {"mean": mean}, seeds, comparison)
