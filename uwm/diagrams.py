"""Drawings: Fig. 1a (concept), Fig. 1b (architecture), and the drawing helpers they share with
experiment 00's figures (``uwm.experiments.theorem.plots``: the orbit and the check over U(d)).

``concept_figure`` and ``architecture_figure`` need no data. Every function returns a ``matplotlib.figure.Figure`` already released by pyplot (nothing
shown twice, nothing saved: the notebook shows it as the cell's value and saves it through
``uwm.style.save_figure``).
Only patches, lines, annotations and mathtext; fonts come from the shared rcParams.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrowPatch, FancyBboxPatch


# one colour per Hilbert-space dimension in the theorem panels (Okabe-Ito, distinct from the
# model colours of uwm.style)
DIM_COLORS = {2: "#E69F00", 4: "#009E73", 16: "#CC79A7"}
ONLINE = "#DCEBF7"  # online branch fill
TARGET = "#ECECEC"  # target branch fill
PREDICT = "#FBE3CC"  # predictor fill
LOSS = "#F6D3D0"  # loss fill
EDGE = "#333333"
ACCENT = "#0072B2"  # UWM blue
VECTOR = "#D55E00"  # vector-latent vermillion


def _figure(figsize) -> Figure:
    """A figure made by pyplot (so the notebook's inline backend can render it when it is the
    cell's value) and at once released by pyplot (so it is shown once, not a second time at the
    end of the cell, and never accumulates). The backend is whatever the caller has."""
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=figsize)
    plt.close(fig)
    return fig


# ---------------------------------------------------------------------------------------------
# geometry helpers for the Bloch-ball drawings


def _rotate(r: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues rotation of the vector r about ``axis`` by ``angle`` (a qubit's Bloch vector
    under exp(-i (h . sigma / 2) t) rotates about h by |h| t)."""
    k = axis / np.linalg.norm(axis)
    return r * np.cos(angle) + np.cross(k, r) * np.sin(angle) + k * (k @ r) * (1 - np.cos(angle))


def _project(p: np.ndarray, azim: float = -0.9, elev: float = 0.35) -> tuple[np.ndarray, np.ndarray]:
    """Orthographic view: (..., 3) points -> (..., 2) screen coordinates and (...) depth (> 0: front)."""
    ca, sa, ce, se = np.cos(azim), np.sin(azim), np.cos(elev), np.sin(elev)
    right = np.array([-sa, ca, 0.0])
    up = np.array([-se * ca, -se * sa, ce])
    towards = np.array([ce * ca, ce * sa, se])
    return np.stack([p @ right, p @ up], -1), p @ towards


def _sphere_outline(ax, radius: float, color: str, lw: float, ls: str = "-", alpha: float = 1.0, z: int = 1):
    """Silhouette and equator (front solid, back dashed) of a sphere in the orthographic view."""
    ax.add_patch(Circle((0, 0), radius, fill=False, ec=color, lw=lw, ls=ls, alpha=alpha, zorder=z))
    t = np.linspace(0, 2 * np.pi, 200)
    eq = radius * np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], -1)
    xy, depth = _project(eq)
    for front in (True, False):
        m = depth >= 0 if front else depth < 0
        seg = np.where(m[:, None], xy, np.nan)
        ax.plot(seg[:, 0], seg[:, 1], color=color, lw=0.6 * lw, ls="-" if front else (0, (2, 2)),
                alpha=alpha * (1.0 if front else 0.6), zorder=z)


# ---------------------------------------------------------------------------------------------
# Fig. 1a: point latent vs belief latent


def concept_figure() -> Figure:
    """Fig. 1a. Left: a vector-latent JEPA predicts one point, between the futures the context
    allows. Right: UWM-JEPA's latent is a mixed state; the unitary predictor moves it on its
    isospectral orbit (a sphere of fixed radius in the Bloch ball), steered by the action a."""
    fig = _figure(figsize=(7.0, 2.9))
    ax_v, ax_b = fig.subplots(1, 2, gridspec_kw={"wspace": 0.08})
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.02, top=0.88)

    # --- left: point latent ----------------------------------------------------------------
    fig.text(0.02, 0.96, "Point latent (vector JEPA)", fontweight="bold", fontsize=8, va="top")
    rng = np.random.default_rng(3)
    t = np.linspace(0, 1, 6)
    ctx = np.stack([0.8 + 2.2 * t, 1.4 + 0.9 * np.sin(2.4 * t)], -1)
    ax_v.plot(ctx[:, 0], ctx[:, 1], color="#999999", lw=0.8, zorder=1)
    ax_v.scatter(ctx[:, 0], ctx[:, 1], s=10, color="#777777", zorder=2)
    ax_v.annotate(r"$z_t = E_\theta(o_{\leq t})$", ctx[-1], xytext=(-6, -22), textcoords="offset points",
                  fontsize=7, ha="center")
    ax_v.text(ctx[0, 0] - 0.1, ctx[0, 1] + 0.3, "context", fontsize=6.5, color="#555555", ha="center")
    # two hidden modes (e.g. v > 0 and v < 0) compatible with the same context
    modes = [np.array([5.6, 3.45]), np.array([5.9, 0.75])]
    for m, lab in zip(modes, ("future if $v>0$", "future if $v<0$")):
        pts = m + 0.22 * rng.standard_normal((9, 2))
        ax_v.scatter(pts[:, 0], pts[:, 1], s=12, facecolor="none", edgecolor=ACCENT, lw=0.7, zorder=2)
        ax_v.text(m[0] + 0.45, m[1] + (0.5 if m[1] > 2 else -0.75), lab, fontsize=6.5, color=ACCENT, ha="center")
    z_hat = 0.5 * (modes[0] + modes[1]) + np.array([-0.1, 0.0])
    ax_v.add_patch(FancyArrowPatch(ctx[-1], z_hat, arrowstyle="-|>", mutation_scale=8, color=VECTOR,
                                   lw=1.1, connectionstyle="arc3,rad=-0.15", zorder=3))
    ax_v.scatter([z_hat[0]], [z_hat[1]], s=36, marker="X", color=VECTOR, zorder=4)
    ax_v.annotate(r"$\hat z_{t+k}$: one point," "\n" "between the modes", z_hat, xytext=(8, -2),
                  textcoords="offset points", fontsize=6.5, color=VECTOR, va="center")
    ax_v.text(0.02, 0.02, "uncertainty has no place to live;\nblind rollout drifts point to point",
              transform=ax_v.transAxes, fontsize=6.5, color="#444444", va="bottom")
    ax_v.set_xlim(0.2, 8.2)
    ax_v.set_ylim(-0.6, 4.6)

    # --- right: belief latent on an isospectral orbit ------------------------------------
    fig.text(0.52, 0.96, "Belief latent (UWM-JEPA)", fontweight="bold", fontsize=8, va="top")
    _sphere_outline(ax_b, 1.0, "#888888", 0.8)  # pure states
    r0 = 0.62
    ax_b.add_patch(Circle((0, 0), r0, color=ACCENT, alpha=0.07, lw=0, zorder=0))
    _sphere_outline(ax_b, r0, ACCENT, 1.0, z=1)  # the orbit {U rho U^dagger}: |r| fixed
    ax_b.scatter([0], [0], s=8, color="#555555", zorder=3)
    ax_b.annotate(r"$I/d$", (0, 0), xytext=(-0.3, -0.36), fontsize=6.5, color="#555555", ha="center", va="top",
                  arrowprops={"arrowstyle": "-", "color": "#888888", "lw": 0.5, "shrinkA": 1, "shrinkB": 2})
    start = r0 * np.array([0.2, -0.9, 0.35]) / np.linalg.norm([0.2, -0.9, 0.35])
    h0, h1 = np.array([0.0, 0.0, 1.0]), np.array([0.6, 0.6, 0.0])  # H(a) = H0 + a H1 as rotation axes
    for a in (-2, -1, 0, 1, 2):
        h = h0 + 0.5 * a * h1
        traj = np.array([_rotate(start, h, s) for s in np.linspace(0, 1.5, 60)])
        xy, depth = _project(traj)
        col = ACCENT if a == 0 else ("#56B4E9" if a > 0 else "#0B4F7C")
        ax_b.plot(xy[:, 0], xy[:, 1], color=col, lw=1.0, alpha=1.0 if depth[-1] >= 0 else 0.55, zorder=4)
        ax_b.add_patch(FancyArrowPatch(xy[-3], xy[-1], arrowstyle="-|>", mutation_scale=7, color=col, lw=0,
                                       zorder=5))
        radial = xy[-1] / np.linalg.norm(xy[-1])
        ax_b.annotate(f"$a={a:+d}$" if a else "$a=0$", xy[-1], xytext=tuple(9 * radial), textcoords="offset points",
                      fontsize=6, color=col, va="center", ha="left" if radial[0] > 0.3 else "center")
    p0, _ = _project(start)
    ax_b.scatter([p0[0]], [p0[1]], s=22, color=ACCENT, edgecolor="white", lw=0.6, zorder=6)
    ax_b.annotate(r"$\rho_t$", p0, xytext=(-10, -4), textcoords="offset points", fontsize=7.5, color=ACCENT,
                  ha="right", va="center")
    ax_b.text(1.12, 0.93, "pure states\n(Bloch sphere)", fontsize=6.5, color="#666666", ha="left", va="top")
    ax_b.text(1.12, 0.25, "isospectral orbit\n" r"$\{U\rho_t U^\dagger\}$: spectrum," "\npurity, entropy fixed",
              fontsize=6.5, color=ACCENT, ha="left", va="top")
    ax_b.text(1.12, -0.55, r"$U(a)=e^{-i(H_0+aH_1)\Delta t}$" "\nactions steer the\ntrajectory on the orbit",
              fontsize=6.5, color="#333333", ha="left", va="top")
    ax_b.set_xlim(-1.15, 2.25)
    ax_b.set_ylim(-1.22, 1.22)
    ax_b.set_aspect("equal", adjustable="box")
    for ax in (ax_v, ax_b):
        ax.set_xticks([])
        ax.set_yticks([])
        for sp in ax.spines.values():
            sp.set_visible(False)
    return fig


# ---------------------------------------------------------------------------------------------
# Fig. 1b: architecture


def _box(ax, xy, w, h, text, fc, fontsize=7.0, ec=EDGE, lw=0.7, ls="-", **kw):
    """Rounded box centred at xy with centred text; returns its (left, right, bottom, top)."""
    x, y = xy
    ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.02,rounding_size=0.12",
                                fc=fc, ec=ec, lw=lw, ls=ls, zorder=2))
    ax.text(x, y, text, ha="center", va="center", fontsize=fontsize, zorder=3, linespacing=1.35, **kw)
    return x - w / 2, x + w / 2, y - h / 2, y + h / 2


def _arrow(ax, p, q, text=None, offset=(0, 0.16), color=EDGE, ls="-", fontsize=7.0, rad=0.0, lw=0.9, **kw):
    ax.add_patch(FancyArrowPatch(p, q, arrowstyle="-|>", mutation_scale=8, color=color, lw=lw, ls=ls,
                                 shrinkA=0, shrinkB=0, connectionstyle=f"arc3,rad={rad}", zorder=1))
    if text:
        mx, my = (p[0] + q[0]) / 2 + offset[0], (p[1] + q[1]) / 2 + offset[1]
        ax.text(mx, my, text, ha="center", va="bottom", fontsize=fontsize, color=color, zorder=3, **kw)


def architecture_figure(head: str = "none") -> Figure:
    """Fig. 1b. Online branch: o<=t -> filter E_theta -> rho_t -> unitary predictor (actions in)
    -> Tr_env -> g_phi -> h_hat. Target branch: o<=t+k -> EMA encoder E_xi -> Tr_env -> g_phi ->
    sg[h+]. Both meet in the JEPA loss; the EMA update links E_theta to E_xi.

    head: the model's projection head (`uwm.model.UWMConfig.head`, default "none", checked by
    the tests). The figure draws what runs: with "none" the g_phi boxes are dashed and marked
    optional, and the loss reads the 63 features of the reduced state directly."""
    optional = head == "none"
    g_text = r"$g_\phi$" + ("\n(optional)" if optional else "")
    g_kw = dict(ls=(0, (3, 2)), ec="#888888", color="#666666", fontsize=6.0) if optional else {}
    fig = _figure(figsize=(7.0, 2.75))
    ax = fig.add_axes([0.0, 0.0, 1.0, 1.0])
    ax.set_xlim(0, 14.2)
    ax.set_ylim(0, 5.6)
    ax.axis("off")
    yt, yb, bh = 3.55, 1.05, 1.15  # online row, target row, box height

    # online branch
    o1 = _box(ax, (0.85, yt), 1.35, 0.8, "observations\n" r"$o_{\leq t}$", "white")
    e1 = _box(ax, (3.25, yt), 2.75, bh,
              r"online encoder $E_\theta$" "\n" r"filter from $I/16$: $\rho \leftarrow$"
              "\n" r"$(K(o){\otimes}I)\,\rho\,(K(o){\otimes}I)^\dagger/\mathrm{tr}$", ONLINE)
    p1 = _box(ax, (6.85, yt), 2.6, bh,
              "unitary predictor\n" r"$U(a)=e^{-i(H_0+aH_1)\Delta t}$" "\n"
              r"$\hat\rho_{t+k}=U_{t+k-1}\cdots U_t\,\rho_t\,U_t^\dagger\cdots$", PREDICT)
    t1 = _box(ax, (9.45, yt), 1.0, 0.7, r"$\mathrm{Tr}_{\mathrm{env}}$", "white")
    g1 = _box(ax, (10.9, yt), 0.95, 0.7, g_text, "white" if optional else ONLINE, **g_kw)
    act = _box(ax, (6.85, 5.1), 2.6, 0.5, r"actions $a_t,\ldots,a_{t+k-1}$", "white", fontsize=6.8)
    _arrow(ax, (o1[1], yt), (e1[0], yt))
    _arrow(ax, (e1[1], yt), (p1[0], yt), r"$\rho_t$", fontsize=7.5)
    _arrow(ax, (6.85, act[2]), (6.85, p1[3]))
    _arrow(ax, (p1[1], yt), (t1[0], yt), r"$\hat\rho_{t+k}$", fontsize=7.5, offset=(0, 0.14))
    _arrow(ax, (t1[1], yt), (g1[0], yt))
    ax.text((e1[1] + p1[0]) / 2, yt - 0.12, r"$16{\times}16$", fontsize=6, color="#666666", ha="center", va="top")
    ax.text((t1[1] + g1[0]) / 2, yt - 0.12, r"$8{\times}8$", fontsize=6, color="#666666", ha="center", va="top")

    # target branch (no predictor: the EMA encoder has seen the future)
    o2 = _box(ax, (0.85, yb), 1.35, 0.8, "observations\n" r"$o_{\leq t+k}$", "white")
    e2 = _box(ax, (3.25, yb), 2.75, 0.9, r"EMA target encoder $E_\xi$" "\n(same filter, no gradient)", TARGET)
    t2 = _box(ax, (9.45, yb), 1.0, 0.7, r"$\mathrm{Tr}_{\mathrm{env}}$", "white")
    g2 = _box(ax, (10.9, yb), 0.95, 0.7, g_text, "white" if optional else TARGET, **g_kw)
    _arrow(ax, (o2[1], yb), (e2[0], yb))
    _arrow(ax, (e2[1], yb), (t2[0], yb), r"$\tilde\rho_{t+k}$", fontsize=7.5)
    _arrow(ax, (t2[1], yb), (g2[0], yb))
    ax.plot([10.9, 10.9], [g2[3] + 0.05, g1[2] - 0.05], color="#777777", lw=0.6, ls=(0, (1, 1.5)), zorder=1)
    ax.text(10.98, (yt + yb) / 2, "shared", fontsize=6, color="#777777", ha="left", va="center", rotation=90)

    # EMA update E_theta -> E_xi
    _arrow(ax, (2.3, e1[2]), (2.3, e2[3]), color=ACCENT, ls=(0, (3, 2)), lw=0.9)
    ax.text(2.2, (e1[2] + e2[3]) / 2, "EMA\n" r"$\xi \leftarrow \tau\xi+(1-\tau)\theta$" "\n" r"$\tau=0.99$",
            fontsize=6.5, color=ACCENT, ha="right", va="center", linespacing=1.3)

    # loss
    lx, ly = 13.0, (yt + yb) / 2
    loss = _box(ax, (lx, ly), 2.2, 1.15, "JEPA loss\n" r"$\|\hat h_{t+k}-\mathrm{sg}[h^+_{t+k}]\|^2$", LOSS)
    _arrow(ax, (g1[1], yt), (lx, loss[3]), None, rad=-0.25)
    ax.text(12.35, yt + 0.12, r"$\hat h_{t+k}$", fontsize=7.5, ha="left", va="bottom")
    _arrow(ax, (g2[1], yb), (lx, loss[2]), None, rad=0.25, ls=(0, (3, 2)))
    ax.text(11.45, yb - 0.12, r"$\mathrm{sg}[h^+_{t+k}]$", fontsize=7.5, ha="left", va="top")
    # stop-gradient mark on the target edge
    sx, sy = 12.25, yb + 0.3
    ax.plot([sx - 0.12, sx + 0.04], [sy - 0.14, sy + 0.14], color="#B00000", lw=1.2, zorder=4)
    ax.plot([sx - 0.02, sx + 0.14], [sy - 0.14, sy + 0.14], color="#B00000", lw=1.2, zorder=4)
    ax.text(sx + 0.3, sy - 0.08, "stop-gradient", fontsize=6, color="#B00000", ha="left", va="top")

    ax.text(0.15, yt + 0.85, "online branch (trained)", fontsize=6.5, color="#1F5F8B", ha="left",
            fontweight="bold")
    ax.text(0.15, yb - 0.75, "target branch", fontsize=6.5, color="#555555", ha="left", fontweight="bold")
    if optional:
        ax.text(14.1, 0.12, r"default: no head ($g_\phi$ = identity), the loss reads the 63 features of $\rho_S$",
                fontsize=6, color="#666666", ha="right", va="bottom")
    return fig


# ---------------------------------------------------------------------------------------------
# notebook 00: orbit picture and Theorem S1 check


def bloch_view(points, elev: float = 22.0, azim: float = 150.0, decimals: int = 9) -> np.ndarray:
    """Screen coordinates (right, up) of 3-D points seen orthographically from elevation `elev`
    and azimuth `azim` (degrees, mplot3d's convention). Elementwise float64 only (no BLAS, whose
    kernels differ between CPUs in the last bit) and rounded to `decimals`, so that a last-bit
    difference of sin/cos or of the inputs cannot move a drawn pixel."""
    e, a = np.deg2rad(elev), np.deg2rad(azim)
    right = (-np.sin(a), np.cos(a), 0.0)
    up = (-np.sin(e) * np.cos(a), -np.sin(e) * np.sin(a), np.cos(e))
    p = np.asarray(points, float)
    x = p[..., 0] * right[0] + p[..., 1] * right[1] + p[..., 2] * right[2]
    y = p[..., 0] * up[0] + p[..., 1] * up[1] + p[..., 2] * up[2]
    return np.round(np.stack([x, y], axis=-1), decimals) + 0.0  # + 0.0: no -0.0
