"""Experiment 02 · collapse: its claims' rules, registered into the audit (`uwm.audit`)."""
from __future__ import annotations

from ...audit.rules import (compare, Data, Finding, fmt, mean_std, Missing, NOT_REPRODUCED, Paper, PARTLY, pm,
    register_claim, REGISTRY, REPRODUCED, seeds_text)


# ----------------------------------------------------------------------------- 02 collapse

def _collapsed(r: dict, r2_min: float, rank_min: float) -> bool:
    return r["probe_r2"] < r2_min or r["effective_rank"] < rank_min


@register_claim("collapse-rule", "under the paper's failure rule UWM-JEPA and LSTM-JEPA do not collapse and "
                "sit above the GRU, orthogonal-RNN and MLP encoders", "02_collapse", evidence=("collapse",),
                paper=(("rule:", "collapse.r2_threshold"), ("or", "collapse.rank_threshold")),
                note="Fig. S2: UWM and LSTM both non-collapsed and high-probe, GRU fails by rank, MLP by probe")
def _collapse_rule(D: Data, P: Paper) -> Finding:
    """Applies the paper's rule (collapsed when probe R² or effective rank is below the paper's
    thresholds) to every seed. Reproduced when no UWM and no LSTM seed collapses and both models'
    mean R² exceed the mean of each weaker encoder (GRU, orthogonal RNN, MLP). Partly when no UWM
    seed collapses but the rest does not hold. Not reproduced when a UWM seed collapses."""
    r2_min, rank_min = P.num("collapse.r2_threshold"), P.num("collapse.rank_threshold")
    rows = [r for r in D.rows("collapse") if "probe_r2" in r and "effective_rank" in r and "model" in r]
    models = {}
    for r in rows:
        models.setdefault(r["model"], []).append(r)
    if "uwm" not in models or "lstm" not in models:
        raise Missing("collapse.json has no UWM or no LSTM rows with probe_r2 and effective_rank")
    n_coll = {m: sum(_collapsed(r, r2_min, rank_min) for r in rs) for m, rs in models.items()}
    mean = {m: mean_std(r["probe_r2"] for r in rs)[0] for m, rs in models.items()}
    weaker = [m for m in ("gru", "ortho", "mlp") if m in models]
    top = bool(weaker) and min(mean["uwm"], mean["lstm"]) > max(mean[m] for m in weaker)
    parts = [f"{m} R² {pm(r['probe_r2'] for r in rs)}, rank {fmt(mean_std(r['effective_rank'] for r in rs)[0])}, "
             f"{n_coll[m]}/{len(rs)} collapsed" for m, rs in models.items()]
    seeds = sorted({r.get("seed") for r in rows})
    if n_coll["uwm"]:
        verdict, reason = NOT_REPRODUCED, f"{n_coll['uwm']} UWM seed(s) collapse"
    elif n_coll["lstm"] == 0 and top:
        verdict, reason = REPRODUCED, "no UWM/LSTM seed collapses; both above " + ", ".join(weaker)
    else:
        verdict = PARTLY
        reason = "; ".join(x for x in [f"{n_coll['lstm']} LSTM seed(s) collapse" if n_coll["lstm"] else "",
                                       "" if top else "UWM/LSTM not above every weaker encoder"
                                       + ("" if weaker else " (none in the data)")] if x)
    return Finding(verdict, "; ".join(parts) + f" ({seeds_text(seeds)})", reason,
                   {"mean_r2": mean, "collapsed": n_coll}, seeds)


@register_claim("anti-collapse", "UWM-JEPA stays non-collapsed under all six anti-collapse protocols", "02_collapse",
                evidence=("collapse",),
                paper=tuple((reg, f"anti_collapse.{reg}") for reg in
                    ("none", "contrastive", "ema_only", "ema_vicreg", "ema_barlow", "ema_logdet")))
def _anti_collapse(D: Data, P: Paper) -> Finding:
    """Applies the paper's collapse rule to every seed of every protocol of Table S1. Reproduced
    when no run collapses and every protocol of the paper is in the data. Partly when some runs
    collapse but no protocol collapses on every seed, or a protocol is absent. Not reproduced when
    some protocol collapses on every seed."""
    r2_min, rank_min = P.num("collapse.r2_threshold"), P.num("collapse.rank_threshold")
    rows = [r for r in D.rows("collapse", "sweep") if "probe_r2" in r and "effective_rank" in r and "regulariser" in r]
    if not rows:
        raise Missing("collapse.json has no `sweep` rows with probe_r2 and effective_rank")
    by = {}
    for r in rows:
        by.setdefault(r["regulariser"], []).append(r)
    wanted = [pid.split(".", 1)[1] for _, pid in REGISTRY["anti-collapse"].paper]
    absent = [w for w in wanted if w not in by]
    coll = {g: sum(_collapsed(r, r2_min, rank_min) for r in rs) for g, rs in by.items()}
    all_coll = [g for g, rs in by.items() if coll[g] == len(rs)]
    total = sum(coll.values())
    if all_coll:
        verdict, reason = NOT_REPRODUCED, f"{', '.join(all_coll)} collapse(s) on every seed"
    elif total == 0 and not absent:
        verdict, reason = REPRODUCED, "no run collapses"
    else:
        verdict = PARTLY
        reason = "; ".join(x for x in [f"{total} run(s) collapse" if total else "",
                                       f"absent: {', '.join(absent)}" if absent else ""] if x)
    ours = "; ".join(f"{g} {pm(r['probe_r2'] for r in rs)} ({coll[g]}/{len(rs)} collapsed)" for g, rs in by.items())
    seeds = sorted({r.get("seed") for r in rows})
    comparison = [compare(P, f"anti_collapse.{g}", [r["probe_r2"] for r in by[g]]) for g in wanted if g in by]
    return Finding(verdict, f"{ours} ({seeds_text(seeds)})", reason,
                   {"collapsed": coll, "mean_r2": {g: mean_std(r["probe_r2"] for r in rs)[0] for g, rs in by.items()}},
                   seeds, comparison)
