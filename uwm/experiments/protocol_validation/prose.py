"""Experiment 07 · the filter-tying validation: its generated prose and table captions (every number from the data)."""
from __future__ import annotations

from ... import numbers, schemas
from ...prose import bullets


# ----------------------------------------------------------------------------- 07: the multiverse

@schemas.guarded
def protocol_validation_summary(data: dict) -> str:
    sc, ch = data["scores"], data["chosen"]
    return bullets([f"Rule, fixed before the runs: {data['config']['rule']}.",
                     "Scores: " + ", ".join(f"{k} {numbers.fmt(v)}" for k, v in sc.items()) + ".",
                     f"Default filter tying: **{ch['filter_tying']}**."])
