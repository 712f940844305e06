"""Experiment 06 · ablations: its generated prose and table captions (every number from the data)."""
from __future__ import annotations

import inspect

from ... import plots as P
from ... import prose as shared
from ... import schemas, style
from ...prose import bullets, pm, profile_note
from ...prose import probe_note, show_table  # noqa: F401  (the notebook's shared cells)
from . import plots


# ============================================================================ 06 ablations

CAPTIONS = {
    "table_s2_lstm_cf_tuning": "LSTM-CF tuning: indicator readout on target latents and after blind "
                               "rollout per action condition, mean ± std over {seeds}.",
    "table_s3_supervised_control": "Directly supervised recurrent control: indicator accuracy with correct "
                                   "and wrong actions, mean ± std over {seeds}.",
    "table_full_state": "Full-state linear probe of (x, v) at t+K: R² on target and blind latents, per "
                        "component, and the blind velocity-sign accuracy, mean ± std over {seeds}.",
    "ours_fig_ablations": "The three ablations at a glance. A: LSTM-CF tuning, the target-latent readout and "
                          "the blind accuracies per action condition (named under each point), dashed: the "
                          "majority class; B: the supervised control, correct against wrong actions; C: the "
                          "full-state probe on target latents and after blind rollout. " + style.CAPTION_MEAN
                          + " " + style.CAPTION_MEDIAN + " " + style.CAPTION_PAPER,
}
"""The captions of this experiment's tables and figures, by file name (`caption`)."""


caption = shared.captioner(CAPTIONS, plots)


@schemas.guarded
def ablations_tuning(data: dict) -> str:
    groups = P.group_by(data["rows"], ("hidden", "lr"))
    out = []
    for h, lr in plots.tuning_configs(data):
        rs = groups[(h, lr)]
        one = sum(1 for r in rs for c in (r.get("conditions") or {}).values()
                  if 0 in (c.get("predicted_counts") or [1, 1]))
        n = sum(len(r.get("conditions") or {}) for r in rs)
        out.append(f"{plots.tuning_label(h, lr)}: target {pm([P.lookup(r, 'target', 'accuracy') for r in rs])}, "
                   f"blind correct {pm([P.lookup(r, 'conditions', 'correct', 'accuracy') for r in rs])}, "
                   f"wrong {pm([P.lookup(r, 'conditions', 'wrong', 'accuracy') for r in rs])} "
                   f"(majority {pm([r.get('majority_accuracy') for r in rs])}); one-class predictions in "
                   f"{one} of {n} (seed, condition) pairs.")
    return bullets(out)


@schemas.guarded
def ablations_supervised(data: dict) -> str:
    _, rows = inspect.unwrap(plots.table_s3_supervised_control)(data)  # all seeds only: not paper-matched
    return bullets(f"{cfg}: correct {c}, wrong {w}, correct − wrong {d}." for cfg, _, c, w, d in rows) \
        or "The data hold no supervised control."


@schemas.guarded
def ablations_full_state(data: dict) -> str:
    groups = P.group_by(data.get("full_state") or [], "model")
    return bullets(
        f"{P.label(m)}: mean R² target {pm([r.get('target_mean_r2') for r in rs])}, blind "
        f"{pm([r.get('blind_mean_r2') for r in rs])}; blind velocity-sign accuracy "
        f"{pm([r.get('blind_velocity_sign_accuracy') for r in rs])}." for m, rs in groups.items()) \
        or "The data hold no full-state probe."


@schemas.guarded
def ablations_summary(data: dict) -> str:
    return "\n\n".join([profile_note(data), "**LSTM-CF tuning.**", ablations_tuning(data),
                        "**Supervised control.**", ablations_supervised(data),
                        "**Full-state probe.**", ablations_full_state(data)])
