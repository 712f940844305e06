"""Experiment 09 · belief (ours): its figure and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

from matplotlib.figure import Figure

from ... import numbers, style
from ...plots import (PREDICTOR_COLORS as COLORS, _categorical, _errorbar_points, _figure, _get, _groups,
                      _line_band, _offsets, _panel)
from ...plots import interval_cell as cell
from ...plots import predictor_label as label

THIRDS = ("narrow", "middle", "wide")
NOT_DEFINED = "n/a (vector latent)"
"""The entropy cells of a vector latent: it has no entropy, and the table says so."""


def models(data: dict) -> list:
    return [m for m in data["config"].get("models", []) if any(r.get("model") == m for r in data["rows"])]


def horizons(data: dict) -> list:
    return [str(k) for k in data["config"].get("horizons", [])]


def _vals(rows, key, k, *sub):
    return [_get(r, key, k, *sub) for r in rows]


def fig_belief(data: dict) -> Figure:
    """A, held-out R² of the linear probe from each latent to the posterior mean and to the
    posterior std of v, at the end of the context; B, the posterior-std R² along the blind
    rollout; C, coverage of the latent readout's 90 % interval for v, overall and by third of
    the posterior's std, against the nominal rate and the exact posterior's own coverage."""
    fig, (a, b, c) = _figure(style.TEXT_WIDTH, 2.9, 1, 3, width_ratios=[1.2, 1.0, 1.3])
    ms, groups = models(data), _groups(data["rows"], "model")
    offs = _offsets(2, 0.5)
    for i, m in enumerate(ms):
        for (key, name, hatch), off in zip((("mean_v_r2", "posterior mean", None),
                                            ("std_v_r2", "posterior std", "///")), offs):
            _errorbar_points(a, i + off, _vals(groups[m], key, "0"), COLORS.get(m, "#999999"), width=0.22,
                             bar=True, hatch=hatch, label=name if i == 0 else None, mean_size=3)
    a.axhline(0, color=style.COLORS["baseline"], lw=0.6, ls=":")
    _categorical(a, [label(m) for m in ms], rotation=40)
    a.set_ylabel("held-out R² of the linear probe (v)")
    a.set_ylim(min(-0.1, a.get_ylim()[0]), 1.02)
    a.legend(loc="upper left", bbox_to_anchor=(0.0, -0.42), ncol=2, fontsize=5.5)
    _panel(a, "A", "the posterior of v, decoded")
    ks = horizons(data)
    for m in ms:
        _line_band(b, [int(k) for k in ks], [[_get(r, "std_v_r2", k) for k in ks] for r in groups[m]],
                   COLORS.get(m, "#999999"), label=label(m))
    b.axhline(0, color=style.COLORS["baseline"], lw=0.6, ls=":")
    b.set_xlabel("rollout step k (0: context end)")
    b.set_ylabel("R² of the posterior std of v")
    _panel(b, "B", "std along the rollout")
    cols = ("all", *THIRDS)
    offs = _offsets(len(ms), 0.8)
    for m, off in zip(ms, offs):
        for j, t in enumerate(cols):
            _errorbar_points(c, j + off, _vals(groups[m], "coverage", "0", t), COLORS.get(m, "#999999"),
                             width=0.8 / max(len(ms), 1), mean_size=2.5, label=label(m) if j == 0 else None)
    post = _get(data, "posterior", "0", "coverage_90") or {}
    c.scatter(range(len(cols)), [post.get(t) for t in cols], marker="_", s=120, color="black", zorder=5,
              label="exact posterior")
    c.axhline(data["config"].get("nominal", 0.9), color="black", ls="--", lw=0.7, label="nominal")
    _categorical(c, list(cols))
    c.set_xlabel("third of the posterior std")
    c.set_ylabel("coverage of the 90 % interval for v")
    c.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=5.2)
    _panel(c, "C", "readout calibration")
    return fig


def table_belief(data: dict):
    """Per model, at the end of the context: R² of the posterior mean, the posterior std and v
    itself; Spearman of the latent's entropy (joint, reduced) against the posterior's; coverage
    of the readout's 90 % interval overall and in the narrowest and widest third; mean [95 %
    interval] over seeds."""
    header = ["latent", "R² mean(v)", "R² std(v)", "R² v", "Spearman S(ρ)", "Spearman S(ρ_S)",
              "coverage, all", "coverage, narrow", "coverage, wide"]
    groups = _groups(data["rows"], "model")
    out = []
    for m in models(data):
        g = groups[m]
        vector = all(r.get("latent") == "vector" for r in g)
        ent = [NOT_DEFINED] * 2 if vector else [cell(_vals(g, key, "0")) for key in
                                                ("entropy_spearman_joint", "entropy_spearman_reduced")]
        out.append([label(m), *(cell(_vals(g, key, "0")) for key in ("mean_v_r2", "std_v_r2", "v_r2")), *ent,
                    *(cell(_vals(g, "coverage", "0", t)) for t in ("all", "narrow", "wide"))])
    return header, out


def table_posterior(data: dict):
    """The exact posterior on the held-out set, per step k: its own 90 % interval's coverage of
    v (overall and by third of its std), its mean std of v, its mean entropy, and the R² of its
    mean as a predictor of v. The filter's check on real data: coverage near 0.90."""
    header = ["k", "coverage, all", "narrow", "middle", "wide", "mean std(v)", "mean entropy (nats)",
              "R² of the posterior mean"]
    out = []
    for k in horizons(data):
        p = _get(data, "posterior", k) or {}
        cov = p.get("coverage_90") or {}
        out.append([k, *(numbers.fmt(cov.get(t)) for t in ("all", *THIRDS)), numbers.fmt(p.get("mean_std_v")),
                    numbers.fmt(p.get("mean_entropy")), numbers.fmt(p.get("posterior_mean_v_r2"))])
    return header, out
