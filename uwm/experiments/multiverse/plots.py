"""Experiment 07 · the multiverse of protocol readings: its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import math
import textwrap

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ... import numbers, schemas
from ...plots import _panel, MISSING


AXIS_LABELS = {"obs_phase": "phase", "filter_tying": "tying", "probe": "probe", "readout": "readout",
               "vector_protocol": "vector", "teacher_fed": "TF fed", "target_projection": "target"}
"""Short names of the multiverse's axes for the indicator strips (an axis not named here shows as its key)."""


def multiverse_claims(claims: list[dict]) -> list[dict]:
    """The claims the multiverse maps and that have a statistic in every universe."""
    return [c for c in claims if c.get("holds_in") and all("mean" in u for u in c["holds_in"]["universes"])]


VERDICT_COLORS = {"reproduced": "#1B7837", "partly": "#E08214", "not reproduced": "#B2182B"}


def fig_multiverse(claims: list[dict], paper: dict | None = None) -> Figure:
    """Specification curves: for each mapped claim, its statistic in every universe (mean and
    the per-seed points), universes sorted by the mean, the default universe ringed, the paper's
    value as a dashed line, the point's colour the universe's verdict; below each curve an
    indicator panel marks the choices in which the universe departs from the default."""
    cs = multiverse_claims(claims)
    ncol = 2
    nrow = max(1, math.ceil(len(cs) / ncol))
    fig = Figure(figsize=(6.8, 2.0 * nrow), layout="constrained")
    outer = fig.add_gridspec(nrow, ncol)
    axes_names = _axes(cs)
    for i, c in enumerate(cs):
        inner = outer[i // ncol, i % ncol].subgridspec(2, 1, height_ratios=[2.2, 1], hspace=0.05)
        top, bottom = fig.add_subplot(inner[0]), fig.add_subplot(inner[1])
        us = sorted(c["holds_in"]["universes"], key=lambda u: (u["mean"], u["label"]))
        default = next(u["choices"] for u in us if u["label"] == "default")
        for x, u in enumerate(us):
            col = VERDICT_COLORS.get(u["verdict"], "#777777")
            top.scatter(np.full(len(u["values"]), x), u["values"], s=4, color=col, alpha=0.45, linewidths=0)
            top.scatter([x], [u["mean"]], s=16, color=col, zorder=3)
            if u["label"] == "default":
                top.scatter([x], [u["mean"]], s=60, facecolors="none", edgecolors="black", lw=0.8, zorder=4)
            for j, ax_name in enumerate(axes_names):
                if u["choices"].get(ax_name) != default.get(ax_name):
                    bottom.scatter([x], [j], s=9, marker="s", color="#333333")
        ref = (c.get("interval") or {}).get("paper")
        if ref is not None:
            top.axhline(ref, color="#555555", ls="--", lw=0.7)
        top.set_xticks([])
        top.set_xlim(-0.6, len(us) - 0.4)
        top.set_ylabel(_wrap(c["holds_in"]["universes"][0].get("statistic", "")), fontsize=5.5, linespacing=1.1)
        _panel(top, chr(ord("A") + i), f"{c['id']}: reproduced in {c['holds_in']['reproduced']} of {c['holds_in']['tried']}")
        bottom.set_yticks(range(len(axes_names)))
        bottom.set_yticklabels([AXIS_LABELS.get(a, a) for a in axes_names], fontsize=5)
        bottom.set_ylim(-0.6, len(axes_names) - 0.4)
        bottom.set_xlim(-0.6, len(us) - 0.4)
        bottom.set_xticks(range(len(us)))
        bottom.set_xticklabels([])
        bottom.grid(axis="y", lw=0.3, color="#DDDDDD")
    handles = [Line2D([], [], ls="", marker="o", color=v, ms=4) for v in VERDICT_COLORS.values()]
    handles += [Line2D([], [], ls="", marker="o", mfc="none", mec="black", ms=6), Line2D([], [], ls="--", color="#555555")]
    fig.legend(handles, list(VERDICT_COLORS) + ["default universe", "paper's value"], loc="outside lower center",
               ncol=5, fontsize=6)
    return fig


def _axes(claims: list[dict]) -> list[str]:
    """The axes the universes choose on: those of `AXIS_LABELS` in its order, then any other."""
    seen = {a for c in claims for u in c["holds_in"]["universes"] for a in u.get("choices", {})}
    return [a for a in AXIS_LABELS if a in seen] + sorted(seen - set(AXIS_LABELS))


LABEL_WIDTH = 24
"""Characters per line of a panel's statistic label: about the height of a curve panel at 5.5 pt."""
LABEL_LINES = 4


def _wrap(text: str) -> str:
    """A statistic's name as a y-axis label, wrapped on words to fit beside its panel (shortened
    with "…" only past `LABEL_LINES` lines)."""
    return textwrap.fill(" ".join(str(text).split()), width=LABEL_WIDTH, max_lines=LABEL_LINES, placeholder=" …",
                         break_on_hyphens=False)


def table_multiverse(claims: list[dict]):
    """Every mapped claim that has a statistic in some universe, in every universe: the verdict,
    the statistic's mean and its per-seed values. Claims without a statistic in any universe (the
    ladder rungs, derived from their supporting claims, and any claim without a headline number)
    are left out: their rows would hold verdicts only (`unmapped_statistics`)."""
    header = ["claim", "universe", "verdict", "statistic", "mean", "per seed"]
    rows = []
    for c in claims:
        h = c.get("holds_in")
        if not h or not any("mean" in u for u in h["universes"]):
            continue
        for u in h["universes"]:
            rows.append([c["id"], u["label"], u["verdict"], u.get("statistic", "—"),
                         numbers.fmt(u["mean"]) if "mean" in u else MISSING,
                         ", ".join(numbers.fmt(v) for v in u.get("values", [])) or MISSING])
    return header, rows


def unmapped_statistics(claims: list[dict]) -> list[dict]:
    """The mapped claims `table_multiverse` leaves out: no statistic in any universe."""
    return [c for c in claims if c.get("holds_in") and not any("mean" in u for u in c["holds_in"]["universes"])]


# Every public fig_*/table_* builder refuses NaN, infinities, wrong-typed values and keys missing on
# one seed (uwm.schemas.value_problem) instead of drawing or averaging around them.
schemas.guard_module(globals())
