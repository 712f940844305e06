"""Experiment 04 · blind rollout: its claims' rules, registered into the audit (`uwm.audit`)."""
from __future__ import annotations

from ...audit.rules import (compare, Data, Finding, finite_value, fmt, mean_std, Missing, NOT_REPRODUCED, Paper,
    PARTLY, pm, register_claim, REPRODUCED, seeds_text)


# ----------------------------------------------------------------------------- 04 blind rollout

def _blind(D: Data, key: str) -> dict:
    """{model: {horizon (str): {seed: value}}} of a per-horizon dict in blind_rollout rows."""
    out = {}
    for r in D.rows("blind_rollout"):
        d = r.get(key)
        if "model" not in r or not isinstance(d, dict):
            continue
        for k, v in d.items():
            out.setdefault(r["model"], {}).setdefault(str(k), {})[r.get("seed")] = finite_value(v, f"`{key}.{k}`")
    return out


@register_claim("delta-r2", "under blind rollout UWM-JEPA loses less probe R² than the matched LSTM-JEPA at the "
                "short horizons k = 1 and k = 3", "04_blind_rollout", evidence=("blind_rollout",),
                paper=(("UWM k=1", "delta_r2.uwm.k1"), ("k=3", "delta_r2.uwm.k3"), ("LSTM k=1", "delta_r2.lstm.k1"),
               ("k=3", "delta_r2.lstm.k3"), ("abstract: UWM loses", "abstract.delta_r2.uwm_bound")))
def _delta_r2(D: Data, P: Paper) -> Finding:
    """Reproduced when UWM's mean ΔR² (teacher − blind) is below the plain-MLP LSTM-JEPA's at both
    k = 1 and k = 3 (Table 3's headline), below the paper's bound ("fewer than ten points") at both,
    and below the residual-MLP LSTM-JEPA's where that variant is in the data. Partly when UWM is
    below the plain LSTM at both horizons but the rest fails. Not reproduced when the plain LSTM
    loses as little as UWM or less at k = 1 or at k = 3."""
    dr = _blind(D, "delta_r2")
    if "uwm" not in dr or "lstm_mlp" not in dr:
        raise Missing("blind_rollout.json has no `delta_r2` rows for uwm and lstm_mlp")
    ks = [str(P.row(pid).get("horizon")) for pid in ("delta_r2.uwm.k1", "delta_r2.uwm.k3")]
    for m in ("uwm", "lstm_mlp"):
        if not all(k in dr[m] for k in ks):
            raise Missing(f"blind_rollout.json has no ΔR² of {m} at k = {', '.join(ks)}")
    mean = {m: {k: mean_std(v.values())[0] for k, v in h.items()} for m, h in dr.items()}
    main = all(mean["uwm"][k] < mean["lstm_mlp"][k] for k in ks)
    bound = P.num("abstract.delta_r2.uwm_bound")
    small = all(mean["uwm"][k] < bound for k in ks)
    resid = "lstm_residual" in mean and all(k in mean["lstm_residual"] for k in ks)
    below_resid = all(mean["uwm"][k] < mean["lstm_residual"][k] for k in ks) if resid else True
    if not main:
        verdict = NOT_REPRODUCED
        worse = [k for k in ks if mean["uwm"][k] >= mean["lstm_mlp"][k]]
        reason = "plain LSTM loses as little or less at k = " + ", ".join(worse)
    else:
        verdict = REPRODUCED if small and below_resid else PARTLY
        reason = "; ".join(["UWM below plain LSTM at k = " + ", ".join(ks),
                            "below the paper's bound" if small else "not below the paper's bound",
                            ("below residual LSTM" if below_resid else "not below residual LSTM") if resid
                            else "residual LSTM not in the data"])
    ours = "; ".join(f"{m} " + ", ".join(f"k={k} {pm(dr[m][k].values())}" for k in sorted(dr[m], key=int))
                     for m in dr)
    seeds = sorted({s for h in dr.values() for v in h.values() for s in v})
    comparison = [compare(P, f"delta_r2.{theirs}.k{k}", dr[m][str(k)])
                  for theirs, m in (("uwm", "uwm"), ("lstm", "lstm_mlp"))
                  for k in sorted((int(x) for x in dr[m]), key=int) if f"delta_r2.{theirs}.k{k}" in P.rows]
    return Finding(verdict, f"{ours} ({seeds_text(seeds)})", reason, {"mean_delta_r2": mean}, seeds, comparison)


@register_claim("retrieval", "UWM-JEPA's predicted latents retrieve the right future target better than LSTM-JEPA "
                "with plain and residual MLP predictors at every retrieval horizon", "04_blind_rollout",
                evidence=("blind_rollout",), paper=(("horizons", "setup.retrieval_horizons"),),
                note="Fig. 3A only (no values stated): UWM far above both LSTM-JEPA variants")
def _retrieval(D: Data, P: Paper) -> Finding:
    """Reproduced when UWM's mean top-1 retrieval exceeds both LSTM-JEPA variants' at every
    retrieval horizon in the data and exceeds its own no-predictor baseline at every horizon.
    Partly when UWM beats both LSTM variants at half the horizons or more but not all of this
    holds. Not reproduced when it beats them at fewer than half the horizons."""
    ret, base = _blind(D, "retrieval"), _blind(D, "retrieval_no_predictor")
    lstms = [m for m in ("lstm_mlp", "lstm_residual") if m in ret]
    if "uwm" not in ret or not lstms:
        raise Missing("blind_rollout.json has no `retrieval` rows for uwm and an LSTM variant")
    ks = sorted(ret["uwm"], key=int)
    mean = {m: {k: mean_std(v.values())[0] for k, v in h.items()} for m, h in ret.items()}
    wins = [k for k in ks if all(k in mean[m] and mean["uwm"][k] > mean[m][k] for m in lstms)]
    bmean = {k: mean_std(v.values())[0] for k, v in base.get("uwm", {}).items()}
    beats_base = bool(bmean) and all(k in bmean and mean["uwm"][k] > bmean[k] for k in ks)
    if len(wins) == len(ks) and beats_base and len(lstms) == 2:
        verdict = REPRODUCED
    elif 2 * len(wins) >= len(ks):
        verdict = PARTLY
    else:
        verdict = NOT_REPRODUCED
    reason = "; ".join(x for x in [
        f"UWM above {' and '.join(lstms)} at {len(wins)} of {len(ks)} horizons",
        "above its no-predictor baseline" if beats_base else "not above its no-predictor baseline at every k",
        "" if len(lstms) == 2 else "one LSTM variant absent"] if x)
    ours = "; ".join(f"{m} " + ", ".join(f"k={k} {pm(ret[m][k].values())}" for k in sorted(ret[m], key=int))
                     for m in ret)
    if bmean:
        ours += "; UWM no predictor " + ", ".join(f"k={k} {fmt(bmean[k])}" for k in sorted(bmean, key=int))
    seeds = sorted({s for h in ret.values() for v in h.values() for s in v})
    return Finding(verdict, f"{ours} ({seeds_text(seeds)})", reason,
                   {"mean_retrieval": mean, "no_predictor": bmean}, seeds)


@register_claim("long-horizon", "reduced-state retention is limited at long horizons: UWM-JEPA's blind probe "
                "degrades well beyond the trained horizon", "04_blind_rollout", evidence=("blind_rollout",),
                paper=(("UWM ΔR² k=1", "delta_r2.uwm.k1"), ("k=20", "delta_r2.uwm.k20")))
def _long_horizon(D: Data, P: Paper) -> Finding:
    """Reproduced when, for UWM, the mean ΔR² at the longest horizon in the data exceeds the mean
    ΔR² at k = 1 and the mean blind R² at the longest horizon is below the mean blind R² at k = 1.
    Partly when only one of the two holds. Not reproduced when neither holds (retention does not
    degrade)."""
    dr, blind = _blind(D, "delta_r2").get("uwm"), _blind(D, "blind_r2").get("uwm")
    if not dr or not blind:
        raise Missing("blind_rollout.json has no `delta_r2` / `blind_r2` rows for uwm")
    k0 = str(P.row("delta_r2.uwm.k1").get("horizon"))
    kmax = max(dr, key=int)
    if k0 not in dr or k0 not in blind or kmax not in blind or kmax == k0:
        raise Missing(f"blind_rollout.json lacks UWM horizons k = {k0} and a longer one")
    grows = mean_std(dr[kmax].values())[0] > mean_std(dr[k0].values())[0]
    falls = mean_std(blind[kmax].values())[0] < mean_std(blind[k0].values())[0]
    verdict = REPRODUCED if grows and falls else PARTLY if grows or falls else NOT_REPRODUCED
    ours = (f"UWM ΔR² k={k0} {pm(dr[k0].values())}, k={kmax} {pm(dr[kmax].values())}; "
            f"blind R² k={k0} {pm(blind[k0].values())}, k={kmax} {pm(blind[kmax].values())}")
    reason = (f"ΔR² {'grows' if grows else 'does not grow'}, blind R² {'falls' if falls else 'does not fall'} "
              f"from k = {k0} to {kmax}")
    seeds = sorted(dr[kmax])
    return Finding(verdict, f"{ours} ({seeds_text(seeds)})", reason, {}, seeds,
                   [compare(P, f"delta_r2.uwm.k{kmax}", dr[kmax])] if f"delta_r2.uwm.k{kmax}" in P.rows else [])
