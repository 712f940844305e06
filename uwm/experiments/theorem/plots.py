"""Experiment 00 · Theorem S1 / Corollary S2: its figures (the orbit, the check over U(d)) and table.

The drawing helpers shared with the concept figure (projection, sphere outline, the Bloch
view, colours) stay in `uwm.diagrams`.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ... import style
from ...plots import decade_axis
from ...diagrams import DIM_STYLES, pyplot_figure, bloch_view


def _legend(fig, entries, ncols):
    """The figure's one legend, under the panels (as every figure's, `uwm.plots.figure_legend`)."""
    handles, labels = zip(*entries)
    fig.legend(handles, labels, loc="outside lower center", ncols=ncols, borderaxespad=0.2, handletextpad=0.5)


def _dim_kw(d, line=False):
    st = DIM_STYLES.get(d, DIM_STYLES[None])
    if line:
        return dict(color=st["color"], ls=st["ls"])
    return dict(marker=st["marker"], color=st["color"])


def orbit_figure(orbit: dict) -> Figure:
    """Qubit picture of Theorem S1 from ``data["orbit"]``: (a) the unitary orbit of rho (sphere of
    radius |r_rho|) in the Bloch ball, sigma off it, the nearest orbit point U* rho U*^dagger =
    orbit projection, the geodesic from rho to it; (b) loss vs angle to r_sigma on the orbit:
    Haar samples on the analytic curve, minimum = closed form; (c) the optimiser's loss minus
    the closed form per iteration for d = 2, 4, 16 (quadratic convergence to rounding). Greys
    only: ρ, σ and d are no models (the model colours of `uwm.style` mean models)."""
    fig = pyplot_figure(figsize=(style.TEXT_WIDTH, 2.75))
    fig.set_layout_engine("constrained")
    gs = fig.add_gridspec(1, 3, width_ratios=(1.0, 1.0, 1.0))
    ax3 = fig.add_subplot(gs[0])
    ax_a = fig.add_subplot(gs[1])
    ax_p = fig.add_subplot(gs[2])
    ink, mid, light, band = (style.GREYS[k] for k in ("ink", "mid", "light", "band"))

    r_rho, r_sig = np.array(orbit["rho"]), np.array(orbit["sigma"])
    opt = np.array(orbit["optimum"])
    samples, s_loss = np.array(orbit["samples"]), np.array(orbit["sample_loss"])
    cf = orbit["closed_form"]

    # (a) Bloch ball, projected by `bloch_view` (orthographic, float64, rounded) and drawn in 2-D:
    # mplot3d's projection goes through BLAS, and a different BLAS kernel moved pixels.
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 37), np.linspace(0, np.pi, 19))
    sph = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
    for line in [*sph[::3], *sph[:, ::3].transpose(1, 0, 2)]:  # parallels, then meridians
        ax3.plot(*bloch_view(line).T, color="#DDDDDD", lw=0.25)
    ax3.add_patch(Circle((0, 0), orbit["radius_rho"], color=band, lw=0))
    ax3.scatter(*bloch_view(samples[::3]).T, s=0.8, color=mid, alpha=0.6, lw=0)
    ax3.plot(*bloch_view(orbit["geodesic"]["bloch"]).T, color=ink, lw=1.0)
    ax3.plot(*bloch_view([np.zeros(3), r_sig]).T, color=mid, lw=0.6, ls=(0, (1, 1.5)))
    ax3.scatter(*bloch_view([r_rho]).T, color=ink, s=18, zorder=4)
    ax3.scatter(*bloch_view([r_sig]).T, facecolors="white", edgecolors=ink, linewidths=0.8, s=18, marker="s", zorder=4)
    ax3.scatter(*bloch_view([opt]).T, color=ink, s=40, marker="*", zorder=5)
    for k, lab in enumerate("xyz"):  # Bloch axes through the centre
        e = np.zeros(3)
        e[k] = 1.15
        ax3.plot(*bloch_view([-e, e]).T, color=light, lw=0.4)
        ax3.text(*bloch_view([1.25 * e])[0], f"${lab}$", fontsize=style.FONT["tick"], color=mid, ha="center",
                 va="center")
    ax3.set_xlim(-1.3, 1.3)
    ax3.set_ylim(-1.3, 1.3)
    ax3.set_aspect("equal")
    ax3.set_axis_off()
    style.panel(ax3, "A", r"orbit of $\rho$ (qubit, Bloch ball)", pad=9)

    # (b) loss vs angle on the orbit
    unit = r_sig / np.sqrt(r_sig[0] ** 2 + r_sig[1] ** 2 + r_sig[2] ** 2)
    # elementwise, not `samples @ unit` (BLAS), and rounded: the same pixels on every CPU
    cos = (samples[:, 0] * unit[0] + samples[:, 1] * unit[1] + samples[:, 2] * unit[2]) / np.sqrt(
        samples[:, 0] ** 2 + samples[:, 1] ** 2 + samples[:, 2] ** 2)
    ang = np.round(np.arccos(np.clip(cos, -1, 1)), 9)
    ax_a.plot(orbit["angle_curve"]["angle"], orbit["angle_curve"]["loss"], color=ink, lw=0.9)
    ax_a.scatter(ang, s_loss, s=2, color=mid, alpha=0.7, lw=0, zorder=3)
    ax_a.axhline(cf, color=style.GREYS["dark"], lw=0.9, ls=(0, (3, 2)))
    ax_a.set_xlabel(r"angle $\theta$ between $r$ and $r_\sigma$ (rad)")
    ax_a.set_ylabel(r"$\|U\rho U^\dagger-\sigma\|_F^2$")
    ax_a.set_xlim(0, np.pi)
    ax_a.set_ylim(0, None)
    style.panel(ax_a, "B", "loss on the orbit")

    # (c) convergence of the optimiser to the closed form
    for tr in orbit["traces"]:
        gap = np.abs(np.array(tr["loss_minus_closed"]))
        ax_p.plot(np.arange(len(gap)), np.maximum(gap, 1e-18), ms=2.5, lw=0.8, mfc="white",
                  **_dim_kw(tr["d"]), ls=DIM_STYLES.get(tr["d"], DIM_STYLES[None])["ls"])
    ax_p.axhspan(1e-18, 1e-15, color=band, lw=0, zorder=0)
    decade_axis(ax_p, "y", lo=1e-18, hi=3.0, every=3, anchor="bottom")
    ax_p.set_xlabel("Newton iteration (one random start)")
    ax_p.set_ylabel(r"$|\mathrm{loss} - \mathrm{closed\ form}|$")
    style.panel(ax_p, "C", "descent to the bound")

    from matplotlib.lines import Line2D
    entries = [(Line2D([], [], ls="none", marker="o", ms=4, color=ink), r"$\rho$"),
               (Line2D([], [], ls="none", marker="s", ms=4, mfc="white", mec=ink), r"$\sigma$ (off the orbit)"),
               (Line2D([], [], ls="none", marker="*", ms=6, color=ink), r"$U^\star\rho U^{\star\dagger}$: orbit projection"),
               (Line2D([], [], color=ink, lw=0.9), r"$(|r|^2+|r_\sigma|^2-2|r||r_\sigma|\cos\theta)/2$"),
               (Line2D([], [], ls="none", marker="o", ms=2, color=mid), r"$U\rho U^\dagger$, Haar-random $U$"),
               (Line2D([], [], color=style.GREYS["dark"], ls=(0, (3, 2))),
                r"closed form $\|\lambda^\downarrow(\rho)-\lambda^\downarrow(\sigma)\|^2$")]
    entries += [(Line2D([], [], ms=2.5, mfc="white", lw=0.8, **_dim_kw(tr["d"]),
                        ls=DIM_STYLES.get(tr["d"], DIM_STYLES[None])["ls"]), f"$d={tr['d']}$") for tr in orbit["traces"]]
    from matplotlib.patches import Patch
    entries.append((Patch(facecolor=band), "float64 rounding"))
    _legend(fig, entries, ncols=3)
    return fig


def _floor(x, lo: float = 1e-18) -> np.ndarray:
    return np.maximum(np.asarray(x, dtype=float), lo)


def theorem_figure(data: dict) -> Figure:
    """Theorem S1 across random pairs, from ``uwm.experiments.theorem.compute``'s payload: (a) numerical
    minimum over U(d) vs the closed form (on y = x); (b) histogram of |numerical - closed| and
    |loss(U*) - closed|, per d; (c) Corollary S1: Haar-random unitaries all lie above the bound.
    Greys, one marker and one line style per d (d is no model)."""
    rows = data["rows"]
    tol = data["config"]["tolerances"]
    fig = pyplot_figure(figsize=(style.TEXT_WIDTH, 2.75))
    fig.set_layout_engine("constrained")
    ax_s, ax_h, ax_c = fig.subplots(1, 3)
    dims = sorted({r["d"] for r in rows})
    cf_all = _floor([r["closed_form"] for r in rows])
    lo, hi = cf_all.min() / 3, max(cf_all.max(), max(r["haar_loss_mean"] for r in rows)) * 3
    ink = style.GREYS["ink"]

    for d in dims:
        rs = [r for r in rows if r["d"] == d]
        cf = _floor([r["closed_form"] for r in rs])
        kw = _dim_kw(d)
        for ax, key in ((ax_s, "numerical_min"), (ax_c, "haar_loss_min")):
            ax.scatter(cf, _floor([r[key] for r in rs]), s=5, marker=kw["marker"], facecolors="white",
                       edgecolors=kw["color"], linewidths=0.5, alpha=0.9)
    for ax in (ax_s, ax_c):
        ax.plot([lo, hi], [lo, hi], color=style.GREYS["mid"], lw=0.7, zorder=0)
        decade_axis(ax, "x", lo=lo, hi=hi, every=2)
        decade_axis(ax, "y", lo=lo, hi=hi, every=2)
        ax.set_xlabel(r"closed form $\|\lambda^\downarrow(\rho)-\lambda^\downarrow(\sigma)\|^2$")
    ax_s.set_ylabel(r"numerical $\min_U \|U\rho U^\dagger-\sigma\|_F^2$")
    style.panel(ax_s, "A", "optimiser vs closed form")
    ax_c.set_ylabel(r"best of Haar-random $U$")
    style.panel(ax_c, "C", "Corollary S1")
    ax_c.text(0.97, 0.04, "all points on or above $y=x$\n(Corollary S1)", transform=ax_c.transAxes,
              fontsize=style.FONT["note"], ha="right", va="bottom")

    # (b) error histograms on a log axis (exact zeros shown at 1e-18)
    errs_num = {d: _floor([r["abs_err"] for r in rows if r["d"] == d]) for d in dims}
    errs_al = _floor([r["aligned_abs_err"] for r in rows])
    edges = np.logspace(-18, -4, 29)
    for d in dims:
        ax_h.hist(errs_num[d], bins=edges, histtype="step", lw=1.0, **_dim_kw(d, line=True))
    ax_h.hist(errs_al, bins=edges, histtype="stepfilled", color=style.GREYS["band"], lw=0, zorder=0)
    ax_h.axvline(tol["numerical_abs"], **style.REFERENCE["horizon"])
    ax_h.text(tol["numerical_abs"] / 1.5, ax_h.get_ylim()[1] * 0.97, "pass\nthreshold", fontsize=style.FONT["note"],
              color=style.GREYS["dark"], ha="right", va="top")
    decade_axis(ax_h, "x", every=3, anchor="bottom")
    ax_h.set_xlabel(r"$|\mathrm{loss} - \mathrm{closed\ form}|$ (exact 0 at $10^{-18}$)")
    ax_h.set_ylabel("pairs")
    style.panel(ax_h, "B", "absolute error")

    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    entries = []
    for d in dims:
        kw = _dim_kw(d)
        n = sum(r["d"] == d for r in rows)
        entries.append((Line2D([], [], ms=3.5, mfc="white", mec=kw["color"], marker=kw["marker"],
                               **_dim_kw(d, line=True), lw=1.0), f"$d={d}$ ({n} pairs)"))
    entries += [(Patch(facecolor=style.GREYS["band"]), r"$U^\star$ (all $d$)"),
                (Line2D([], [], color=style.GREYS["mid"], lw=0.7), "$y=x$"),
                (Line2D([], [], **style.REFERENCE["horizon"]), "pass threshold")]
    _legend(fig, entries, ncols=3)
    return fig


def _sci(x, digits: int = 1) -> str:
    return "—" if x is None else f"{x:.{digits}e}"


def summary_table(data: dict) -> tuple[list[str], list[list[str]]]:
    """Header and rows of ours_table_theorem (one row per d), from ``data["summary"]``."""
    header = ["d", "pairs", "starts/pair", "max |num − closed|", "max rel. err.", "max |U* − closed|",
              "min (num − closed)", "max S2 residual", "starts at min", "held"]
    n_starts = data["config"]["n_starts"]
    rows = []
    for s in data["summary"]:
        rows.append([
            str(s["d"]), str(s["n_pairs"]), str(n_starts[str(s["d"])]),
            _sci(s["max_abs_err"]), _sci(s["max_rel_err"]), _sci(s["max_aligned_abs_err"]),
            _sci(s["min_gap"]), _sci(max(s["max_s2_closed_form"], s["max_s2_numerical_min"])),
            f"{100 * s['frac_starts_at_min']:.0f}%", "yes" if s["held"] else "NO",
        ])
    return header, rows
