"""The claim ladder: eight rungs derived from the number claims, and the implementation checks
of rungs 1 and 8, read from what the data files recorded."""
from __future__ import annotations

import math

from .rules import dig, register_rung, Data, Finding, Missing, NOT_REPRODUCED, Paper, PARTLY, REPRODUCED


# ----------------------------------------------------------------------------- implementation checks

def _stop_gradient(D: Data, name: str) -> tuple[bool | None, str]:
    """The stop-gradient check that the experiment made on its trained models and recorded
    (`checks.stop_gradient`); None, said plainly, when the data file does not record one."""
    try:
        rec = D.get(name, "checks.stop_gradient")
    except Missing:
        return None, "stop-gradient not recorded in this data file"
    return bool(rec["ok"]), str(rec["text"])


def _uwm_configs(D: Data) -> list[tuple[str, dict]]:
    out = []
    for name, path in (("collapse", "config.train"), ("action_binding", "config.counterfactual")):
        try:
            cfg = D.get(name, path)
        except Missing:
            continue
        if isinstance(cfg, dict) and cfg.get("model") == "uwm":
            out.append((f"{name}.json {path}", cfg))
    if not out:
        raise Missing("no UWM training config in collapse.json (config.train) or "
                      "action_binding.json (config.counterfactual)")
    return out


def _jepa_check(D: Data, P: Paper) -> Finding:
    """Implementation check on the UWM training configs recorded in collapse.json and
    action_binding.json: an EMA target (τ > 0 and a regulariser that keeps the EMA, τ equal to the
    authors' recorded value), a latent target (not a label), stop-gradient on the target branch
    (the check each experiment made on its trained models and recorded, `checks.stop_gradient`;
    partly when a file does not record it), the density-matrix latent on d_sys × d_env of the
    paper, and frozen linear probes recorded. Reproduced when every item holds; not reproduced when
    there is no EMA target or no latent target; partly otherwise."""
    items, core_ok, all_ok = [], True, True
    d_sys, d_env, tau = P.num("setup.d_sys"), P.num("setup.d_env"), P.num("setup.tau")
    for where, cfg in _uwm_configs(D):
        ema = (isinstance(cfg.get("tau"), (int, float)) and cfg["tau"] > 0
               and cfg.get("regulariser") not in ("none", "contrastive"))
        latent = cfg.get("target") in ("teacher", "counterfactual", "passive")
        dims = dig(cfg, "uwm.d_sys") == d_sys and dig(cfg, "uwm.d_env") == d_env
        tau_ok = isinstance(cfg.get("tau"), (int, float)) and math.isclose(cfg["tau"], tau)
        name = where.split(".json")[0]
        sg, sg_text = _stop_gradient(D, name)
        probes = any(k in D.get(name, "config") for k in ("probe", "readout"))
        core_ok &= ema and latent
        all_ok &= ema and latent and dims and tau_ok and bool(sg) and probes
        items.append(f"{where}: EMA target {'yes' if ema else 'NO'} (τ {cfg.get('tau')}), latent target "
                     f"{cfg.get('target')}, d_sys × d_env {dig(cfg, 'uwm.d_sys')} × {dig(cfg, 'uwm.d_env')}, "
                     f"{sg_text}, frozen probes {'recorded' if probes else 'not recorded'}")
    verdict = REPRODUCED if all_ok else PARTLY if core_ok else NOT_REPRODUCED
    return Finding(verdict, "; ".join(items), "implementation check: " + ("all items hold" if all_ok else
                   "EMA and latent target hold, another item does not" if core_ok else "no EMA or no latent target"))


def _testbed_check(D: Data, P: Paper) -> Finding:
    """Implementation check of the testbed recorded in action_binding.json (the indicator's
    simulator): a partially observed spring with the paper's and the authors' records' vocabulary
    (position bins + mask), observation stride, context length, horizon K, action strength, action
    alphabet (as recorded in the data file) and counterfactual targets from simulator state. Reproduced when
    all match; not reproduced when the observation is not partial (stride ≤ 1); partly otherwise."""
    cfg = D.get("action_binding", "config.counterfactual")
    env = cfg.get("env") if isinstance(cfg, dict) else None
    if not isinstance(env, dict):
        raise Missing("action_binding.json has no config.counterfactual.env")
    checks = {
        "vocabulary": (env.get("n_bins", -2) + 1, P.num("setup.vocab_size")),
        "stride": (env.get("stride"), P.num("setup.stride")),
        "context length": (env.get("context_len"), P.num("setup.context_len")),
        "horizon K": (env.get("horizon"), P.num("setup.indicator_horizon")),
        "action strength": (env.get("action_strength"), P.num("setup.action_strength")),
        "target": (cfg.get("target"), "counterfactual"),
    }
    actions = dig(D.get("action_binding", "config"), "actions")  # recorded by the experiment, from the simulator
    checks["actions"] = (sorted(actions) if isinstance(actions, list) else "not recorded in this data file",
                         sorted(P.row("setup.actions")["value"]))
    same = {k: (a == b if not isinstance(a, float) else math.isclose(a, b)) for k, (a, b) in checks.items()}
    partial = isinstance(env.get("stride"), int) and env["stride"] > 1
    verdict = NOT_REPRODUCED if not partial else REPRODUCED if all(same.values()) else PARTLY
    ours = ", ".join(f"{k} {a}" + ("" if same[k] else f" (paper {b})") for k, (a, b) in checks.items())
    diff = [k for k, v in same.items() if not v]
    return Finding(verdict, ours, "implementation check: "
                   + ("the paper's testbed" if not diff else "differs in " + ", ".join(diff)))


# ----------------------------------------------------------------------------- the ladder

register_rung("ladder-1",
              "UWM-JEPA is a JEPA-family model (encoder, EMA target, latent loss, stop-gradient, frozen probes)",
              supports=(), evidence=("collapse", "action_binding"), check=_jepa_check,
              paper=(("", "setup.d_sys"), ("", "setup.d_env")),
              note="definitional (claim ladder rung 1; Table S4 row 'UWM-JEPA')")
register_rung("ladder-2", "its unitary predictor preserves the joint-state spectral invariants under blind rollout",
              supports=("theorem", "invariants"), paper=(("drift", "invariants.max_drift"),),
              note="theorem and numerical check (rung 2)")
register_rung("ladder-3", "the exact guarantee does not transfer to useful reduced-state memory; long-horizon reduced "
              "retention is limited", supports=("reduced-state", "long-horizon"),
              paper=(("UWM ΔR² k=20", "delta_r2.uwm.k20"),), note="rung 3")
register_rung("ladder-4", "on context representation UWM-JEPA ties LSTM-JEPA", supports=("context-probe",),
              paper=(("UWM", "context_probe.uwm"), ("vs LSTM", "context_probe.lstm")), note="rung 4")
register_rung("ladder-5", "under blind rollout UWM-JEPA preserves target-nearness better than the tested LSTM-JEPA MLP "
              "predictors at intermediate horizons", supports=("delta-r2", "retrieval"),
              paper=(("UWM ΔR² k=1", "delta_r2.uwm.k1"), ("LSTM", "delta_r2.lstm.k1")), note="rung 5")
register_rung("ladder-6", "teacher-forced action JEPA ignores the action pathway", supports=("teacher-forced-inert",),
              paper=(("‖H1‖/‖H0‖", "h1h0.teacher"),), note="rung 6")
register_rung("ladder-7", "counterfactual targets induce action-sensitive dynamics",
              supports=("action-term", "commutator", "action-controls", "indicator-uwm-cf"),
              paper=(("‖H1‖/‖H0‖", "h1h0.counterfactual"),), note="rung 7, 'with controls'")
register_rung("ladder-8",
              "UWM-JEPA is a structured testbed for belief-state world models within the studied setting",
              supports=("context-probe",), evidence=("action_binding",), check=_testbed_check,
              note="definitional (rung 8; Table S4 row 'Not universal': the probe tie and a scope statement)")
