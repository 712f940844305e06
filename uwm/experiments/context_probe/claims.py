"""Experiment 03 · context probe: its claims' rules, registered into the audit (`uwm.audit`)."""
from __future__ import annotations

from ...audit.rules import (ALPHA, compare, Data, Finding, fmt, mean_std, Missing, NOT_REPRODUCED, Paper, PARTLY,
    pm, register_claim, REPRODUCED, seeds_text, welch_p)


# ----------------------------------------------------------------------------- 03 context probe

@register_claim("context-probe", "on the held-out context probe UWM-JEPA ties LSTM-JEPA, both far above the "
                "orthogonal RNN, GRU and MLP", "03_context_probe", evidence=("context_probe",),
                paper=(("UWM", "context_probe.uwm"), ("LSTM", "context_probe.lstm"), ("Welch", "context_probe.welch_p"),
               ("Ortho-RNN", "context_probe.ortho"), ("GRU", "context_probe.gru"), ("MLP", "context_probe.mlp")))
def _context_probe(D: Data, P: Paper) -> Finding:
    """Reproduced when UWM and LSTM do not differ significantly (Welch's t-test on the per-seed R²,
    recomputed here, p ≥ 0.05) and both means exceed the mean of each weaker encoder (orthogonal
    RNN, GRU, MLP). Partly when only one of the two holds. Not reproduced when neither holds."""
    rows = [r for r in D.rows("context_probe") if "probe_r2" in r and "model" in r]
    by = {}
    for r in rows:
        by.setdefault(r["model"], {})[r.get("seed")] = float(r["probe_r2"])
    if "uwm" not in by or "lstm" not in by:
        raise Missing("context_probe.json has no UWM or no LSTM rows with probe_r2")
    p = welch_p(by["uwm"].values(), by["lstm"].values())
    if p is None:
        raise Missing("context_probe.json has fewer than two seeds per model: no Welch test")
    tie = p >= ALPHA
    weaker = [m for m in ("ortho", "gru", "mlp") if m in by]
    mean = {m: mean_std(v.values())[0] for m, v in by.items()}
    top = bool(weaker) and min(mean["uwm"], mean["lstm"]) > max(mean[m] for m in weaker)
    verdict = REPRODUCED if tie and top else PARTLY if tie or top else NOT_REPRODUCED
    better = "UWM" if mean["uwm"] > mean["lstm"] else "LSTM"
    reason = "; ".join([f"tie (p = {fmt(p)})" if tie else f"{better} significantly higher (p = {fmt(p)})",
                        "both above " + ", ".join(weaker) if top else "not both above every weaker encoder"])
    ours = "; ".join(f"{m} {pm(v.values())}" for m, v in by.items()) + f"; Welch p = {fmt(p)}"
    seeds = sorted(set(by["uwm"]) | set(by["lstm"]))
    comparison = [compare(P, f"context_probe.{m}", by[m]) for m in ("uwm", "lstm", "ortho", "gru", "mlp") if m in by]
    comparison.append({**compare(P, "context_probe.welch_p", [p]), "n_seeds": len(seeds)})
    return Finding(verdict, f"{ours} ({seeds_text(seeds)})", reason,
                   {"mean_r2": mean, "welch_p": p}, seeds, comparison)
