"""Experiment 07 · the multiverse of protocol readings: its generated prose and table captions (every number from the data)."""
from __future__ import annotations

from ... import numbers
from ...prose import bullets
from ...prose import profile_note, show_table  # noqa: F401  (the notebook's shared cells)
from . import plots

CAPTIONS = {
    "ours_fig_multiverse": "Specification curves: each mapped claim's statistic in every universe of protocol "
                           "readings, universes sorted by it; a universe's point is the mean over its seeds (the "
                           "claim's statistic; the median for ΔR²), small grey points its seeds; fill: the "
                           "verdict of the claim's unchanged rule (filled reproduced, half partly, open not "
                           "reproduced); ringed: the default universe; grey diamond: the paper's mean ± sd "
                           "(data/paper_reported.json). ΔR² panels follow the figures' rule for unbounded "
                           "quantities (symmetric-log axis, linear within ±1); ‖H1‖/‖H0‖ and HS distances are on "
                           "log axes, as in Fig. 2. Under each curve, the choices in which a universe departs from "
                           "the default. Title: reproduced in r of t universes.",
}
"""The caption of this experiment's figure (`caption`)."""


def caption(name: str, claims=None) -> str:
    """The caption of figure `name`."""
    return CAPTIONS.get(name, "")


def _universes(labels) -> str:
    """Universe labels as code, joined by semicolons: a label itself may hold commas
    ("obs_phase=2, filter_tying=h0")."""
    return "; ".join(f"`{x}`" for x in labels)


def _mapped(claims: list[dict]):
    """(claim, holds_in) of every claim the multiverse maps, as the multiverse's curves see it."""
    for c in plots.multiverse_view(claims):
        if c.get("holds_in"):
            yield c, c["holds_in"]


def multiverse_summary(claims: list[dict]) -> str:
    """Per mapped claim: where it holds (or, when it holds in most, where it does not), the
    universe nearest the paper's value and whether that universe is the default reading."""
    out = []
    for c, h in _mapped(claims):
        where = [u["label"] for u in h["universes"] if u["verdict"] == "reproduced"]
        elsewhere = [u["label"] for u in h["universes"] if u["verdict"] != "reproduced"]
        line = f"`{c['id']}`: reproduced in {h['reproduced']} of {h['tried']} universes"
        if where and not elsewhere:
            line += " (every one)"
        elif len(where) > len(elsewhere):
            line += f" (all but {_universes(elsewhere)})"
        elif where:
            line += f" ({_universes(where)})"
        ref = (c.get("interval") or {}).get("paper")
        stats = [u for u in h["universes"] if "mean" in u]
        if ref is not None and stats:
            near = min(stats, key=lambda u: abs(u["mean"] - ref))
            line += (f"; nearest the paper's {numbers.fmt(ref)}: {_universes([near['label']])} ({numbers.fmt(near['mean'])}"
                     f"{', the default reading' if near['label'] == 'default' else ''})")
        out.append(line + ".")
    return bullets(out) or "No claim is mapped: `data/multiverse.json` is absent."


def table_note(claims: list[dict]) -> str:
    """What the table of every claim in every universe leaves out: the mapped claims with no
    statistic in any universe (a rung says what it is derived from); their verdicts per universe
    are in `multiverse_summary`."""
    left = [f"`{c['id']}`" + (f" (derived from {', '.join(f'`{s}`' for s in c['supports'])})" if c.get("supports")
                              else " (no headline statistic)")
            for c in plots.unmapped_statistics(claims)]
    if not left:
        return "Every mapped claim has a statistic in some universe: the table holds them all."
    return ("Left out of the table, having no statistic in any universe (their verdicts per universe are in the "
            "list above): " + "; ".join(left) + ".")


def default_changes(claims: list[dict]) -> str:
    """The verdicts the validated defaults changed: each mapped claim in the default universe
    against the universes that keep the previous default of one validated axis."""
    out = []
    for c, h in _mapped(claims):
        d = next(u for u in h["universes"] if u["label"] == "default")
        for u in h["universes"]:
            if u["label"] in ("vector_protocol=authors", "vector_protocol=tuned") and u["verdict"] != d["verdict"]:
                out.append(f"`{c['id']}`: {u['verdict']} with {u['label']} → {d['verdict']} in the default universe")
    return bullets(out) or "No mapped verdict differs between the two vector protocols."
