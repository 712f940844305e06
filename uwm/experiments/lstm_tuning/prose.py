"""Experiment 02 · the vector-protocol search (lstm_tuning): its generated prose and table captions (every number from the data)."""
from __future__ import annotations

from ... import numbers, protocols, schemas
from ... import plots as P
from ...prose import bullets
from . import plots

CAPTIONS = {
    "ours_fig_lstm_tuning": "The vector-protocol search on the validation seeds. A: each trial's objective (held-out "
                            "probe R², collapsed = 0) in trial order, the running best, the authors' recipe "
                            "(trial 0) ringed; B: the fANOVA importance of each searched parameter.",
}
"""The caption of this experiment's figure (`caption`)."""


def caption(name: str, data: dict | None = None) -> str:
    """The caption of figure `name`."""
    return CAPTIONS.get(name, "")


# ----------------------------------------------------------------------------- 02: the LSTM search

@schemas.guarded
def lstm_tuning_summary(data: dict, in_multiverse: bool = False) -> str:
    """What the search tried, what it chose, and against what; `in_multiverse`: shown in the
    multiverse notebook itself, which maps the other protocol further down."""
    cfg, ch = data["config"], data["chosen"]
    trials = data["trials"]
    authors = next(t for t in trials if t["number"] == 0)
    best = next(t for t in trials if t["number"] == ch["trial"])
    collapsed = sum(all(q["collapsed"] for q in t["per_seed"]) for t in trials)
    r = best["recipe"]
    return bullets([
        f"Budget: {len(trials)} trials, sampler {cfg['sampler']}; UWM-JEPA's settings were chosen from "
        f"{cfg['uwm_settings_count']} that this package records trying.",
        f"Objective, fixed before the search: {cfg['objective']}.",
        f"The authors' recipe (trial 0) scores {numbers.fmt(authors['value'])}: collapsed on "
        f"{sum(bool(q['collapsed']) for q in authors['per_seed'])} of {len(authors['per_seed'])} validation seeds. "
        f"{collapsed} of {len(trials)} trials collapse on every validation seed.",
        f"Best: trial {best['number']}, objective {numbers.fmt(best['value'])}: lr {P.sci(r['lr'], 2)}, "
        f"warm-up {r['warmup']}, τ {r['tau']} ({r['tau_schedule']}), anti-collapse {plots.trial_label(best)}, "
        f"LayerNorm {'yes' if r['head_norm'] == 'layernorm' else 'no'}, {r['head_act'].upper()}, weight decay "
        f"{r['weight_decay']}, clipping {r['grad_clip'] or 'none'}.",
        f"Default vector protocol: **{ch['protocol']}** (the objective decides: tuned only if its best trial "
        f"beats the authors' recipe). {_other(ch['protocol'], in_multiverse)}"])


def _other(chosen: str, in_multiverse: bool) -> str:
    """Where the protocol not chosen is mapped: a universe of the multiverse (notebook 07)."""
    others = [p for p in protocols.AXES["vector_protocol"] if p != chosen]  # the multiverse's axis
    name = f" (`vector_protocol={others[0]}`)" if len(others) == 1 else ""
    where = "one of the universes mapped below" if in_multiverse else "a universe of the multiverse (notebook 07)"
    return f"The other protocol{name} is {where}."
