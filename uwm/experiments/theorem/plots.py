"""Experiment 00 · Theorem S1 / Corollary S2: its figures (the orbit, the check over U(d)) and table.

The drawing helpers shared with the concept figure (projection, sphere outline, the Bloch
view, colours) stay in `uwm.diagrams`.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ... import style
from ...diagrams import ACCENT, DIM_COLORS, VECTOR, _figure, bloch_view


def orbit_figure(orbit: dict) -> Figure:
    """Qubit picture of Theorem S1 from ``data["orbit"]``: (a) the unitary orbit of rho (sphere of
    radius |r_rho|) in the Bloch ball, sigma off it, the nearest orbit point U* rho U*^dagger =
    orbit projection, the geodesic from rho to it; (b) loss vs angle to r_sigma on the orbit:
    Haar samples on the analytic curve, minimum = closed form; (c) the optimiser's loss minus
    the closed form per iteration for d = 2, 4, 16 (quadratic convergence to rounding)."""
    fig = _figure(figsize=(7.0, 2.45))
    gs = fig.add_gridspec(1, 3, width_ratios=(1.15, 1.0, 1.0), left=0.0, right=0.985, bottom=0.17, top=0.89,
                          wspace=0.38)
    ax3 = fig.add_subplot(gs[0])
    ax_a = fig.add_subplot(gs[1])
    ax_p = fig.add_subplot(gs[2])

    r_rho, r_sig = np.array(orbit["rho"]), np.array(orbit["sigma"])
    opt = np.array(orbit["optimum"])
    samples, s_loss = np.array(orbit["samples"]), np.array(orbit["sample_loss"])
    cf = orbit["closed_form"]

    # (a) Bloch ball, projected by `bloch_view` (orthographic, float64, rounded) and drawn in 2-D:
    # mplot3d's projection goes through BLAS, and a different BLAS kernel moved pixels.
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 37), np.linspace(0, np.pi, 19))
    sph = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
    for line in [*sph[::3], *sph[:, ::3].transpose(1, 0, 2)]:  # parallels, then meridians
        ax3.plot(*bloch_view(line).T, color="#CCCCCC", lw=0.25)
    ax3.add_patch(Circle((0, 0), orbit["radius_rho"], color=ACCENT, alpha=0.12, lw=0))
    ax3.scatter(*bloch_view(samples[::3]).T, s=0.8, color=ACCENT, alpha=0.5, lw=0)
    ax3.plot(*bloch_view(orbit["geodesic"]["bloch"]).T, color="black", lw=1.0)
    ax3.plot(*bloch_view([np.zeros(3), r_sig]).T, color=VECTOR, lw=0.5, ls=(0, (1, 1.5)))
    ax3.scatter(*bloch_view([r_rho]).T, color=ACCENT, s=18, label=r"$\rho$", zorder=4)
    ax3.scatter(*bloch_view([r_sig]).T, color=VECTOR, s=18, marker="s", label=r"$\sigma$ (off the orbit)", zorder=4)
    ax3.scatter(*bloch_view([opt]).T, color="black", s=40, marker="*", zorder=5,
                label=r"$U^\star\rho U^{\star\dagger}$ = orbit projection")
    for k, lab in enumerate("xyz"):  # Bloch axes through the centre
        e = np.zeros(3)
        e[k] = 1.15
        ax3.plot(*bloch_view([-e, e]).T, color="#999999", lw=0.4)
        ax3.text(*bloch_view([1.25 * e])[0], f"${lab}$", fontsize=6, color="#666666", ha="center", va="center")
    ax3.set_xlim(-1.3, 1.3)
    ax3.set_ylim(-1.3, 1.3)
    ax3.set_aspect("equal")
    ax3.set_axis_off()
    style.panel(ax3, "A", r"unitary orbit of $\rho$ (qubit, Bloch ball)", pad=6)
    ax3.legend(loc="lower left", bbox_to_anchor=(0.02, -0.16), fontsize=5.5, handletextpad=0.2, borderaxespad=0.0)

    # (b) loss vs angle on the orbit
    unit = r_sig / np.sqrt(r_sig[0] ** 2 + r_sig[1] ** 2 + r_sig[2] ** 2)
    # elementwise, not `samples @ unit` (BLAS), and rounded: the same pixels on every CPU
    cos = (samples[:, 0] * unit[0] + samples[:, 1] * unit[1] + samples[:, 2] * unit[2]) / np.sqrt(
        samples[:, 0] ** 2 + samples[:, 1] ** 2 + samples[:, 2] ** 2)
    ang = np.round(np.arccos(np.clip(cos, -1, 1)), 9)
    ax_a.plot(orbit["angle_curve"]["angle"], orbit["angle_curve"]["loss"], color="black", lw=0.9,
              label=r"$(|r|^2+|r_\sigma|^2-2|r||r_\sigma|\cos\theta)/2$")
    ax_a.scatter(ang, s_loss, s=2, color=ACCENT, alpha=0.6, lw=0, label=r"$U\rho U^\dagger$, Haar-random $U$",
                 zorder=3)
    ax_a.axhline(cf, color=VECTOR, lw=0.9, ls=(0, (3, 2)),
                 label=r"closed form $\|\lambda^\downarrow(\rho)-\lambda^\downarrow(\sigma)\|^2$")
    ax_a.set_xlabel(r"angle $\theta$ between $r$ and $r_\sigma$ (rad)")
    ax_a.set_ylabel(r"$\|U\rho U^\dagger-\sigma\|_F^2$")
    ax_a.set_xlim(0, np.pi)
    ax_a.set_ylim(0, None)
    ax_a.legend(loc="upper left", fontsize=5.5, handlelength=1.4)
    style.panel(ax_a, "B", "loss on the orbit")

    # (c) convergence of the optimiser to the closed form
    for tr in orbit["traces"]:
        gap = np.abs(np.array(tr["loss_minus_closed"]))
        ax_p.plot(np.arange(len(gap)), np.maximum(gap, 1e-18), color=DIM_COLORS.get(tr["d"], "#555555"),
                  marker="o", ms=2, lw=0.8, label=f"$d={tr['d']}$")
    ax_p.axhspan(1e-18, 1e-15, color="#EEEEEE", lw=0, zorder=0)
    ax_p.text(0.98, 0.02, "float64 rounding", transform=ax_p.transAxes, fontsize=5.5, color="#777777",
              ha="right", va="bottom")
    ax_p.set_yscale("log")
    ax_p.set_ylim(1e-18, 3.0)
    ax_p.set_xlabel("Newton iteration (one random start)")
    ax_p.set_ylabel(r"|loss $-$ closed form|")
    ax_p.legend(loc="upper right", fontsize=5.5)
    style.panel(ax_p, "C", "descent to the bound")
    return fig


def _floor(x, lo: float = 1e-18) -> np.ndarray:
    return np.maximum(np.asarray(x, dtype=float), lo)


def theorem_figure(data: dict) -> Figure:
    """Theorem S1 across random pairs, from ``uwm.experiments.theorem.compute``'s payload: (a) numerical
    minimum over U(d) vs the closed form (on y = x); (b) histogram of |numerical - closed| and
    |loss(U*) - closed|, per d; (c) Corollary S1: Haar-random unitaries all lie above the bound."""
    rows = data["rows"]
    tol = data["config"]["tolerances"]
    fig = _figure(figsize=(7.0, 2.35))
    ax_s, ax_h, ax_c = fig.subplots(1, 3)
    fig.subplots_adjust(left=0.075, right=0.99, bottom=0.19, top=0.88, wspace=0.42)
    dims = sorted({r["d"] for r in rows})
    cf_all = _floor([r["closed_form"] for r in rows])
    lo, hi = cf_all.min() / 3, max(cf_all.max(), max(r["haar_loss_mean"] for r in rows)) * 3

    for d in dims:
        rs = [r for r in rows if r["d"] == d]
        col = DIM_COLORS.get(d, "#555555")
        cf = _floor([r["closed_form"] for r in rs])
        ax_s.scatter(cf, _floor([r["numerical_min"] for r in rs]), s=5, color=col, alpha=0.8, lw=0,
                     label=f"$d={d}$ ({len(rs)})")
        ax_c.scatter(cf, _floor([r["haar_loss_min"] for r in rs]), s=5, color=col, alpha=0.8, lw=0,
                     label=f"$d={d}$")
    for ax in (ax_s, ax_c):
        ax.plot([lo, hi], [lo, hi], color="black", lw=0.7, zorder=0)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        ax.set_xlabel(r"closed form $\|\lambda^\downarrow(\rho)-\lambda^\downarrow(\sigma)\|^2$")
    ax_s.set_ylabel(r"numerical $\min_U \|U\rho U^\dagger-\sigma\|_F^2$")
    ax_s.legend(loc="upper left", fontsize=5.5, markerscale=1.5, handletextpad=0.2)
    style.panel(ax_s, "A", "optimiser vs closed form")
    ax_c.set_ylabel(r"best of Haar-random $U$")
    style.panel(ax_c, "C", "no unitary beats the bound")
    ax_c.text(0.97, 0.04, "all points on or above $y=x$\n(Corollary S1)", transform=ax_c.transAxes,
              fontsize=5.5, ha="right", va="bottom")

    # (b) error histograms on a log axis (exact zeros shown at 1e-18)
    errs_num = {d: _floor([r["abs_err"] for r in rows if r["d"] == d]) for d in dims}
    errs_al = _floor([r["aligned_abs_err"] for r in rows])
    edges = np.logspace(-18, -4, 29)
    for d in dims:
        ax_h.hist(errs_num[d], bins=edges, histtype="step", color=DIM_COLORS.get(d, "#555555"), lw=1.0,
                  label=f"optimiser, $d={d}$")
    ax_h.hist(errs_al, bins=edges, histtype="stepfilled", color="#BBBBBB", alpha=0.6, lw=0,
              label=r"$U^\star$ (all $d$)", zorder=0)
    ax_h.axvline(tol["numerical_abs"], color=VECTOR, lw=0.8, ls=(0, (3, 2)))
    ax_h.text(tol["numerical_abs"] / 1.5, ax_h.get_ylim()[1] * 0.97, "pass\nthreshold", fontsize=5.5,
              color=VECTOR, ha="right", va="top")
    ax_h.set_xscale("log")
    ax_h.set_xlabel("|loss − closed form|  (exact 0 at 1e-18)")
    ax_h.set_ylabel("pairs")
    ax_h.legend(loc="center right", bbox_to_anchor=(1.0, 0.55), fontsize=5.5, handlelength=1.2)
    style.panel(ax_h, "B", "absolute error")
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
