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

from . import style


# one grey, marker and line style per Hilbert-space dimension in the theorem panels (d is no
# model: the colours of uwm.style.MODEL_STYLES mean models)
DIM_STYLES = {2: dict(color="#000000", marker="o", ls="-"), 4: dict(color="#808080", marker="s", ls="--"),
              16: dict(color="#404040", marker="^", ls=":"), None: dict(color="#555555", marker="v", ls="-.")}
ONLINE = "#DCEBF7"  # online branch fill
TARGET = "#ECECEC"  # target branch fill
PREDICT = "#FBE3CC"  # predictor fill
LOSS = "#F6D3D0"  # loss fill
EDGE = "#333333"
STOP = "#B00000"  # the stop-gradient mark


def pyplot_figure(figsize) -> Figure:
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
    out = [ax.add_patch(Circle((0, 0), radius, fill=False, ec=color, lw=lw, ls=ls, alpha=alpha, zorder=z))]
    t = np.linspace(0, 2 * np.pi, 200)
    eq = radius * np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], -1)
    xy, depth = _project(eq)
    for front in (True, False):
        m = depth >= 0 if front else depth < 0
        seg = np.where(m[:, None], xy, np.nan)
        out += ax.plot(seg[:, 0], seg[:, 1], color=color, lw=0.6 * lw, ls="-" if front else (0, (2, 2)),
                       alpha=alpha * (1.0 if front else 0.6), zorder=z)
    return out


# ---------------------------------------------------------------------------------------------
# Fig. 1a: point latent vs belief latent


def _tagged(artist, key):
    """Mark a drawing's artist as model `key`'s (`uwm.style.tag`): the vector JEPA's point in the
    LSTM-JEPA's colour, the belief latent in UWM-JEPA's."""
    return style.tag(artist, key)


def concept_figure() -> Figure:
    """Fig. 1a, a 0.48-text-width subfigure. Top: a vector-latent JEPA predicts one point, between
    the futures the context allows. Bottom: UWM-JEPA's latent is a mixed state; the unitary
    predictor moves it on its isospectral orbit (a sphere of fixed radius in the Bloch ball),
    steered by the action a."""
    fig = pyplot_figure(figsize=(style.SUBFIGURE_WIDTH, 3.45))
    ax_v = fig.add_axes(style.inset(fig, 0.0, 0.52, 1.0, 0.40))
    ax_b = fig.add_axes(style.inset(fig, 0.0, 0.0, 1.0, 0.45))
    note, tick = style.FONT["note"], style.FONT["tick"]
    grey, dark = style.GREYS["mid"], style.GREYS["dark"]

    # --- top: point latent -----------------------------------------------------------------
    fig.text(0.01, 0.995, "Point latent (vector JEPA)", fontweight="bold", fontsize=style.FONT["title"], va="top")
    rng = np.random.default_rng(3)
    t = np.linspace(0, 1, 6)
    ctx = np.stack([0.5 + 2.0 * t, 1.5 + 0.9 * np.sin(2.4 * t)], -1)
    ax_v.plot(ctx[:, 0], ctx[:, 1], color=grey, lw=0.8, zorder=1)
    ax_v.scatter(ctx[:, 0], ctx[:, 1], s=8, color=dark, zorder=2)
    ax_v.text(ctx[-1, 0], ctx[-1, 1] - 0.45, r"$z_t = E_\theta(o_{\leq t})$", fontsize=tick, ha="center", va="top")
    ax_v.text(ctx[0, 0], ctx[0, 1] - 0.3, "context", fontsize=note, color=dark, ha="left", va="top")
    # two hidden modes (e.g. v > 0 and v < 0) compatible with the same context
    modes = [np.array([5.0, 3.7]), np.array([5.2, 0.5])]
    for m, lab in zip(modes, ("future if $v>0$", "future if $v<0$")):
        pts = m + 0.2 * rng.standard_normal((9, 2))
        ax_v.scatter(pts[:, 0], pts[:, 1], s=9, facecolor="none", edgecolor=dark, lw=0.6, zorder=2)
        ax_v.text(m[0] + 0.5, m[1], lab, fontsize=note, color=dark, ha="left", va="center")
    z_hat = 0.5 * (modes[0] + modes[1]) + np.array([-0.3, 0.0])
    vec = style.model_style("lstm")["color"]
    _tagged(ax_v.add_patch(FancyArrowPatch(ctx[-1], z_hat, arrowstyle="-|>", mutation_scale=7, color=vec, lw=1.0,
                                           connectionstyle="arc3,rad=-0.15", zorder=3)), "lstm")
    _tagged(ax_v.scatter([z_hat[0]], [z_hat[1]], s=30, marker="X", color=vec, zorder=4), "lstm")
    _tagged(ax_v.text(z_hat[0] + 0.35, z_hat[1], r"$\hat z_{t+k}$: one point," "\nbetween the modes", fontsize=note,
                      color=vec, va="center", ha="left"), "lstm")
    ax_v.text(0.02, 0.0, "uncertainty has no place to live;\nblind rollout drifts point to point",
              transform=ax_v.transAxes, fontsize=note, color=dark, va="bottom")
    ax_v.set_xlim(0.2, 8.4)
    ax_v.set_ylim(-0.9, 4.4)

    # --- bottom: belief latent on an isospectral orbit -------------------------------------
    fig.text(0.01, 0.475, "Belief latent (UWM-JEPA)", fontweight="bold", fontsize=style.FONT["title"], va="top")
    uwm = style.model_style("uwm")["color"]
    _sphere_outline(ax_b, 1.0, grey, 0.8)  # pure states
    r0 = 0.62
    _tagged(ax_b.add_patch(Circle((0, 0), r0, color=uwm, alpha=0.07, lw=0, zorder=0)), "uwm")
    _tagged(_sphere_outline(ax_b, r0, uwm, 1.0, z=1), "uwm")  # the orbit {U rho U^dagger}: |r| fixed
    ax_b.scatter([0], [0], s=6, color=dark, zorder=3)
    ax_b.annotate(r"$I/d$", (0, 0), xytext=(-0.3, -0.4), fontsize=note, color=dark, ha="center", va="top",
                  arrowprops={"arrowstyle": "-", "color": grey, "lw": 0.5, "shrinkA": 1, "shrinkB": 2})
    start = r0 * np.array([0.2, -0.9, 0.35]) / np.linalg.norm([0.2, -0.9, 0.35])
    h0, h1 = np.array([0.0, 0.0, 1.0]), np.array([0.6, 0.6, 0.0])  # H(a) = H0 + a H1 as rotation axes
    for a in (-2, -1, 0, 1, 2):
        h = h0 + 0.5 * a * h1
        traj = np.array([_rotate(start, h, s) for s in np.linspace(0, 1.5, 60)])
        xy, depth = _project(traj)
        ls = "-" if a == 0 else ((0, (3, 1.5)) if a > 0 else (0, (1, 1)))
        _tagged(ax_b.plot(xy[:, 0], xy[:, 1], color=uwm, lw=0.9, ls=ls, alpha=1.0 if depth[-1] >= 0 else 0.6,
                          zorder=4), "uwm")
        _tagged(ax_b.add_patch(FancyArrowPatch(xy[-3], xy[-1], arrowstyle="-|>", mutation_scale=6, color=uwm, lw=0,
                                               zorder=5)), "uwm")
        radial = xy[-1] / np.linalg.norm(xy[-1])
        _tagged(ax_b.annotate(f"$a={a:+d}$" if a else "$a=0$", xy[-1], xytext=tuple(7 * radial),
                              textcoords="offset points", fontsize=note, color=uwm, va="center",
                              ha="left" if radial[0] > 0.3 else "center"), "uwm")
    p0, _ = _project(start)
    _tagged(ax_b.scatter([p0[0]], [p0[1]], s=18, color=uwm, edgecolor="white", lw=0.5, zorder=6), "uwm")
    _tagged(ax_b.annotate(r"$\rho_t$", p0, xytext=(-7, -3), textcoords="offset points", fontsize=tick, color=uwm,
                          ha="right", va="center"), "uwm")
    ax_b.text(1.12, 1.0, "pure states\n(Bloch sphere)", fontsize=note, color=dark, ha="left", va="top")
    _tagged(ax_b.text(1.12, 0.38, "isospectral orbit\n" r"$\{U\rho_t U^\dagger\}$: spectrum," "\npurity, entropy fixed",
                      fontsize=note, color=uwm, ha="left", va="top"), "uwm")
    ax_b.text(1.12, -0.42, r"$U(a)=e^{-i(H_0+aH_1)\Delta t}$" "\nactions steer the\ntrajectory on the orbit",
              fontsize=note, color=dark, ha="left", va="top")
    ax_b.set_xlim(-1.12, 2.3)
    ax_b.set_ylim(-1.12, 1.12)
    ax_b.set_aspect("equal", adjustable="box", anchor="W")
    for ax in (ax_v, ax_b):
        ax.set_axis_off()
    return fig


# ---------------------------------------------------------------------------------------------
# Fig. 1b: architecture


def _box(ax, xy, w, h, text, fc, fontsize=None, ec=EDGE, lw=0.7, ls="-", **kw):
    """Rounded box centred at xy with centred text; returns its (left, right, bottom, top)."""
    x, y = xy
    ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.02,rounding_size=0.15",
                                fc=fc, ec=ec, lw=lw, ls=ls, zorder=2))
    ax.text(x, y, text, ha="center", va="center", fontsize=fontsize or style.FONT["note"], zorder=3,
            linespacing=1.3, **kw)
    return x - w / 2, x + w / 2, y - h / 2, y + h / 2


def _arrow(ax, p, q, text=None, offset=(0.12, 0), color=EDGE, ls="-", fontsize=None, rad=0.0, lw=0.8,
           ha="left", va="center", **kw):
    ax.add_patch(FancyArrowPatch(p, q, arrowstyle="-|>", mutation_scale=7, color=color, lw=lw, ls=ls,
                                 shrinkA=0, shrinkB=0, connectionstyle=f"arc3,rad={rad}", zorder=1))
    if text:
        mx, my = (p[0] + q[0]) / 2 + offset[0], (p[1] + q[1]) / 2 + offset[1]
        ax.text(mx, my, text, ha=ha, va=va, fontsize=fontsize or style.FONT["tick"], color=color, zorder=3, **kw)


def architecture_figure(head: str = "none") -> Figure:
    """Fig. 1b, a 0.48-text-width subfigure, top to bottom. Online branch (left): o<=t -> filter
    E_theta -> rho_t -> unitary predictor (actions in) -> Tr_env -> g_phi -> h_hat. Target branch
    (right): o<=t+k -> EMA encoder E_xi -> Tr_env -> g_phi -> sg[h+]. Both meet in the JEPA loss;
    the EMA update links E_theta to E_xi.

    head: the model's projection head (`uwm.model.UWMConfig.head`, default "none", checked by
    the tests). The figure draws what runs: with "none" the g_phi boxes are dashed and marked
    optional, and the loss reads the 63 features of the reduced state directly."""
    optional = head == "none"
    note = style.FONT["note"]
    grey, dark = style.GREYS["mid"], style.GREYS["dark"]
    g_text = r"$g_\phi$" + (" (optional)" if optional else "")
    g_kw = dict(ls=(0, (3, 2)), ec=grey, color=dark) if optional else {}
    fig = pyplot_figure(figsize=(style.SUBFIGURE_WIDTH, 3.45))
    ax = fig.add_axes(style.inset(fig))
    ax.set_xlim(0, 10)
    ax.set_ylim(0, 10.5)
    ax.axis("off")
    xo, xt = 2.6, 7.75  # online and target columns
    wo, wt = 5.0, 3.9
    xa = xt - 1.0  # the target branch's path below its encoder

    ax.text(0.1, 10.45, "online branch (trained)", fontsize=note, fontweight="bold", color=dark, va="top")
    ax.text(xt - wt / 2, 10.45, "target branch", fontsize=note, fontweight="bold", color=dark, va="top")
    o1 = _box(ax, (xo, 9.4), 3.0, 0.7, r"observations $o_{\leq t}$", "white")
    o2 = _box(ax, (xt, 9.4), 3.0, 0.7, r"observations $o_{\leq t+k}$", "white")
    e1 = _box(ax, (xo, 7.9), wo, 1.5,
              r"online encoder $E_\theta$" "\n" r"filter from $I/16$: $\rho \leftarrow$"
              "\n" r"$(K(o){\otimes}I)\,\rho\,(K(o){\otimes}I)^\dagger/\mathrm{tr}$", ONLINE)
    e2 = _box(ax, (xt, 7.9), wt, 1.5, "EMA target\n" r"encoder $E_\xi$" "\n(same filter,\nno gradient)", TARGET)
    _arrow(ax, (xo, o1[2]), (xo, e1[3]))
    _arrow(ax, (xt, o2[2]), (xt, e2[3]))
    # EMA update E_theta -> E_xi
    _arrow(ax, (e1[1], 7.9), (e2[0], 7.9), color=dark, ls=(0, (2, 1.5)))
    ax.text(xa + 0.25, e2[2] - 0.2, r"EMA: $\xi \leftarrow \tau\xi+(1-\tau)\theta$," "\n" r"$\tau=0.99$", fontsize=note,
            color=dark, ha="left", va="top", linespacing=1.3)

    p1 = _box(ax, (xo, 5.5), wo, 1.4,
              "unitary predictor\n" r"$U(a)=e^{-i(H_0+aH_1)\Delta t}$" "\n"
              r"$\hat\rho_{t+k}=U_{t+k-1}\cdots U_t\,\rho_t\,U_t^\dagger\cdots$", PREDICT)
    act = _box(ax, (xa + 1.55, 5.1), 2.4, 0.9, "actions\n" r"$a_t,\ldots,a_{t+k-1}$", "white")
    _arrow(ax, (act[0], 5.1), (p1[1], 5.1))
    _arrow(ax, (xo, e1[2]), (xo, p1[3]), r"$\rho_t$ ($16{\times}16$)")

    t1 = _box(ax, (xo, 3.95), 1.6, 0.6, r"$\mathrm{Tr}_{\mathrm{env}}$", "white")
    t2 = _box(ax, (xa, 3.95), 1.6, 0.6, r"$\mathrm{Tr}_{\mathrm{env}}$", "white")
    _arrow(ax, (xo, p1[2]), (xo, t1[3]), r"$\hat\rho_{t+k}$")
    _arrow(ax, (xa, e2[2]), (xa, t2[3]), r"$\tilde\rho_{t+k}$", offset=(-0.12, 0.35), ha="right")
    g1 = _box(ax, (xo, 2.85), 2.6, 0.55, g_text, "white" if optional else ONLINE, **g_kw)
    g2 = _box(ax, (xa, 2.85), 2.6, 0.55, g_text, "white" if optional else TARGET, **g_kw)
    _arrow(ax, (xo, t1[2]), (xo, g1[3]), r"$8{\times}8$")
    _arrow(ax, (xa, t2[2]), (xa, g2[3]))
    ax.plot([g1[1] + 0.05, g2[0] - 0.05], [2.85, 2.85], color=grey, lw=0.6, ls=(0, (1, 1.5)), zorder=1)
    ax.text((g1[1] + g2[0]) / 2, 2.95, "shared", fontsize=note, color=dark, ha="center", va="bottom")

    loss = _box(ax, (4.6, 1.45), 4.4, 0.9, "JEPA loss\n" r"$\|\hat h_{t+k}-\mathrm{sg}[h^+_{t+k}]\|^2$", LOSS)
    _arrow(ax, (xo, g1[2]), (loss[0] + 0.8, loss[3]), r"$\hat h_{t+k}$", offset=(-0.35, 0.0), ha="right")
    _arrow(ax, (xa, g2[2]), (loss[1] - 0.8, loss[3]), ls=(0, (3, 2)))
    ax.text(xa + 0.3, 2.2, r"$\mathrm{sg}[h^+_{t+k}]$", fontsize=style.FONT["tick"], ha="left", va="center")
    # stop-gradient mark on the target edge
    sx, sy = xa - 0.45, 2.2
    for dx in (-0.1, 0.1):
        ax.plot([sx + dx - 0.1, sx + dx + 0.1], [sy - 0.17, sy + 0.17], color=STOP, lw=1.1, zorder=4)
    ax.text(loss[1] + 0.15, 1.45, "stop-\ngradient", fontsize=note, color=STOP, ha="left", va="center")
    if optional:
        ax.text(0.1, 0.02, "default: no head ($g_\\phi$ = identity), the loss reads\nthe 63 features of $\\rho_S$",
                fontsize=note, color=dark, ha="left", va="bottom")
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
