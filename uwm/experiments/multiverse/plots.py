"""Experiment 07 · the multiverse of protocol readings: its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import math
import textwrap

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ... import numbers, style
from ...plots import committed_paper, figure_legend, log_axis, MISSING, paper_handle, paper_point, seed_handle
from ...plots import symlog_axis


AXIS_LABELS = {"obs_phase": "phase", "filter_tying": "tying", "probe": "probe", "readout": "readout",
               "vector_protocol": "vector", "teacher_fed": "TF fed", "target_projection": "target"}
"""Short names of the multiverse's axes for the indicator strips (an axis not named here shows as its key)."""


def multiverse_claims(claims: list[dict]) -> list[dict]:
    """The claims the multiverse maps and that have a statistic in every universe."""
    claims = multiverse_view(claims)
    return [c for c in claims if c.get("holds_in") and all("mean" in u for u in c["holds_in"]["universes"])]


VERDICT_MARKERS = {"reproduced": dict(fillstyle="full", mfc=style.GREYS["ink"]),
                   "partly": dict(fillstyle="left", mfc=style.GREYS["ink"], mfcalt="white"),
                   "not reproduced": dict(fillstyle="full", mfc="white")}
"""A universe's verdict, drawn in ink and not in colour (colours are the models'): filled,
half-filled, open."""
NCOLS = 3



def multiverse_view(claims: list[dict]) -> list[dict]:
    """The claims with `holds_in` cut to the multiverse's own universes: the regime experiment's
    calibrated universe (on the reporting seeds, not the multiverse's) is notebook 10's and 11's.
    Every figure, table and summary of notebook 07 reads the claims through it."""
    out = []
    for c in claims:
        h = c.get("holds_in")
        if h:
            us = [u for u in h["universes"] if u.get("choices", {}).get("regime", "default") == "default"]
            h = {k: v for k, v in h.items() if k != "regime"} | {"universes": us} if us else None
        out.append({**c, "holds_in": h})
    return out

def _scale(statistic: str) -> str:
    """The axis of a claim's statistic: the unbounded ΔR² symlog (`style.UNBOUNDED_RULE`), the
    positive ratios and distances that span decades log (as in Fig. 2A and 2B), the rest linear."""
    if "ΔR²" in statistic:
        return "symlog"
    if "‖H1‖/‖H0‖" in statistic or "HS distance" in statistic:
        return "log"
    return "linear"


def _summary(u: dict, scale: str) -> float:
    """A universe's point: the mean of its seeds (the claim's statistic), the median for ΔR²."""
    return float(np.median(u["values"])) if scale == "symlog" else float(u["mean"])


def fig_multiverse(claims: list[dict], paper: dict | None = None) -> Figure:
    """Specification curves: for each mapped claim, its statistic in every universe (the
    universe's point and every seed), universes sorted by that point, the default universe
    ringed, the verdict as the point's fill, the paper's mean ± sd (`paper` defaults to the
    committed numbers) at the right end; below each curve an indicator strip marks the choices
    in which the universe departs from the default."""
    claims = multiverse_view(claims)
    paper = committed_paper(paper)
    cs = multiverse_claims(claims)
    nrow = max(1, math.ceil(len(cs) / NCOLS))
    fig = Figure(figsize=(style.TEXT_WIDTH, min(style.MAX_HEIGHT - 0.2, 2.3 * nrow + 0.45)), layout="constrained")
    outer = fig.add_gridspec(nrow, NCOLS)
    axes_names = _axes(cs)
    drew_paper = False
    for i, c in enumerate(cs):
        inner = outer[i // NCOLS, i % NCOLS].subgridspec(2, 1, height_ratios=[1.85, 1], hspace=0.04)
        top, bottom = fig.add_subplot(inner[0]), fig.add_subplot(inner[1])
        stat = c["holds_in"]["universes"][0].get("statistic", "")
        scale = _scale(stat)
        us = sorted(c["holds_in"]["universes"], key=lambda u: (_summary(u, scale), u["label"]))
        default = next(u["choices"] for u in us if u["label"] == "default")
        along = []
        for x, u in enumerate(us):
            along += list(u["values"])
            top.plot(np.full(len(u["values"]), x), u["values"], ls="none", marker="o", ms=2.0,
                     color=style.GREYS["mid"], alpha=0.6, mew=0)
            top.plot([x], [_summary(u, scale)], ls="none", marker="o", ms=4.5, mec=style.GREYS["ink"], mew=0.8,
                     **VERDICT_MARKERS.get(u["verdict"], VERDICT_MARKERS["not reproduced"]), zorder=3)
            if u["label"] == "default":
                top.plot([x], [_summary(u, scale)], ls="none", marker="o", ms=9, mfc="none", mec=style.GREYS["mid"],
                         mew=0.8, zorder=4)
            for j, ax_name in enumerate(axes_names):
                if u["choices"].get(ax_name) != default.get(ax_name):
                    bottom.plot([x], [j], ls="none", marker="s", ms=2.6, color=style.GREYS["dark"])
        interval = c.get("interval") or {}
        ref = paper.get(interval.get("paper_id")) or ((interval["paper"], None) if interval.get("paper") is not None
                                                        else None)
        drew_paper |= paper_point(top, len(us) - 0.2, ref)
        if ref:
            along += [ref[0] - (ref[1] or 0), ref[0] + (ref[1] or 0)]
        if scale == "symlog":
            symlog_axis(top, along)
        elif scale == "log":
            log_axis(top, along, marks=(1, 3))
        top.set_xticks([])
        for ax in (top, bottom):
            ax.set_xlim(-0.6, len(us) + 0.2)
        top.set_ylabel(_wrap(stat), fontsize=style.FONT["note"], linespacing=1.3)
        h = c["holds_in"]
        style.panel(top, chr(ord("A") + i), f"{c['id']}: {h['reproduced']}/{h['tried']}")
        bottom.set_yticks(range(len(axes_names)))
        bottom.set_yticklabels([AXIS_LABELS.get(a, a) for a in axes_names] if i % NCOLS == 0 else [],
                               fontsize=style.FONT["note"])
        bottom.tick_params(axis="y", length=0 if i % NCOLS else 1.5, pad=1.5)
        bottom.set_ylim(-0.6, len(axes_names) - 0.4)
        bottom.set_xticks(range(len(us)))
        bottom.set_xticklabels([])
        bottom.tick_params(axis="x", length=1.5)
        bottom.grid(axis="y", lw=0.3, color=style.GREYS["band"])

    def mark(**kw):
        return Line2D([], [], ls="none", marker="o", **{"ms": 4.5, "mec": style.GREYS["ink"], "mew": 0.8, **kw})

    entries = [(mark(**VERDICT_MARKERS[v]), f"{v}: a universe's mean ($\\Delta R^2$: median)" if i == 0 else v)
               for i, v in enumerate(VERDICT_MARKERS)]
    entries += [(mark(mfc="none", ms=9, mec=style.GREYS["mid"]), "default universe"), (seed_handle(), style.SEED_LABEL)]
    entries += [(paper_handle(), style.PAPER_LABEL)] if drew_paper else []
    figure_legend(fig, entries, ncols=3)
    return fig


def _axes(claims: list[dict]) -> list[str]:
    """The axes some universe chooses otherwise than the default, those of `AXIS_LABELS` in its
    order, then any other. An axis every universe of the view leaves at its default (the regime:
    `multiverse_view` keeps its default universes only) would be an empty strip."""
    seen = set()
    for c in claims:
        us = c["holds_in"]["universes"]
        default = next(u["choices"] for u in us if u["label"] == "default")
        seen |= {a for u in us for a, v in u.get("choices", {}).items() if v != default.get(a)}
    return [a for a in AXIS_LABELS if a in seen] + sorted(seen - set(AXIS_LABELS))


LABEL_WIDTH = 26
"""Characters per line of a panel's statistic label: about the height of a curve panel at 6 pt."""
LABEL_LINES = 4


def _wrap(text: str) -> str:
    """A statistic's name as a y-axis label, wrapped on words to fit beside its panel (shortened
    with "…" only past `LABEL_LINES` lines), its symbols then set in mathtext (`style.math`);
    "k = 5" stays on one line."""
    plain = " ".join(str(text).split()).replace("k = ", "k\u00a0=\u00a0")
    lines = textwrap.wrap(plain, width=LABEL_WIDTH, max_lines=LABEL_LINES, placeholder=" …", break_on_hyphens=False)
    return "\n".join(style.math(line).replace("\u00a0", " ") for line in lines)


def table_multiverse(claims: list[dict]):
    """Every mapped claim that has a statistic in some universe, in every universe: the verdict,
    the statistic's mean and its per-seed values. Claims without a statistic in any universe (the
    ladder rungs, derived from their supporting claims, and any claim without a headline number)
    are left out: their rows would hold verdicts only (`unmapped_statistics`)."""
    claims = multiverse_view(claims)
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
    claims = multiverse_view(claims)
    return [c for c in claims if c.get("holds_in") and not any("mean" in u for u in c["holds_in"]["universes"])]
