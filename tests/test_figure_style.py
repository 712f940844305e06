"""Every figure at its paper size, from the committed data, read by machine: what a reader sees.

Each figure is built exactly as its notebook builds it, laid out as `uwm.style.save_figure`
lays it out (layout frozen), drawn once with Agg at a low dpi, and then checked:

- **size**: drawn at the width of the slot it fills in the paper's LaTeX (a column, the text
  width, the 0.48 / 0.72 text-width subfigures), and within a page;
- **text**: every text that is drawn is at least 6 pt at print size (the saved file is cropped to
  its tight box and then scaled to the slot), no text overlaps another text, none leaves the canvas,
  and symbols are mathtext (no literal `ρ_S`, `R²_blind` or `tau_schedule`);
- **colour**: one colour (and marker, and fill) per model, the style table's
  (`uwm.style.MODEL_STYLES`): an artist tagged as a model's (`gid="model:KEY"`) has that model's
  colour, an untagged artist never has a colour that looks like a model's, a legend entry that
  names a model shows that model's colour, and across all figures no model has two colours.

Figure functions are called without their bad-value guard (`uwm.schemas.guarded`): the
committed data are checked by `uwm check-data`, and this test is about what is drawn.

The slots below are where the paper places its figures (`\\includegraphics[width=...]`: Fig. 1a
and 1b are 0.48 text-width subfigures, Fig. 2 and 3 full width, Fig. 4 a column, Fig. S1 0.72 and
Fig. S2 the full line of the one-column supplement); our own figures are full width.
"""
from __future__ import annotations

import functools
import importlib
import itertools
import json
import math
import re
from contextlib import contextmanager

import matplotlib
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import Collection
from matplotlib.colors import to_rgba
from matplotlib.legend import Legend
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.text import Text

from uwm import diagrams, paths, plots, style

# ------------------------------------------------------------------ the page (uwm-jepa.tex)

CM = 1 / 2.54
TEXT_WIDTH = (21.0 - 2 * 1.8) * CM          # a4paper, left = right = 1.8 cm
COLUMN_WIDTH = (TEXT_WIDTH - 0.6 * CM) / 2  # twocolumn, columnsep = 0.6 cm
TEXT_HEIGHT = (29.7 - 2 * 2.0) * CM         # top = bottom = 2 cm
MAX_HEIGHT = 0.85 * TEXT_HEIGHT             # a figure with its caption on one page
MIN_PT = 6.0
DPI = 72                                    # one pixel = one point
SLOTS = {"column": COLUMN_WIDTH, "text": TEXT_WIDTH, "half": 0.48 * TEXT_WIDTH, "s1": 0.72 * TEXT_WIDTH}


@functools.lru_cache(maxsize=None)
def _json(name):
    return (paths.DATA / f"{name}.json").read_text(encoding="utf-8")


def _load(name):
    # the committed file as parsed JSON: `uwm check-data` validates it; a fresh dict per figure
    return json.loads(_json(name))


class _plots:
    """An experiment's plots module, its figure functions without the bad-value guard: the data
    are the committed, checked files, and the guard's schema check is not what is tested here."""

    def __init__(self, exp):
        self.module = importlib.import_module(f"uwm.experiments.{exp}.plots")

    def __getattr__(self, name):
        fn = getattr(self.module, name)
        return getattr(fn, "__wrapped__", fn)


def _theorem():
    return json.loads((paths.DATA / "theorem.json").read_text(encoding="utf-8"))


def _claims():
    # what notebook 07 draws: the audit's claims, as committed beside the figures
    return json.loads((paths.FIGURES / "claims.json").read_text(encoding="utf-8"))


# name -> (slot, builder): each builder is its notebook's call
FIGURES = {
    "fig1a_concept": ("half", lambda: diagrams.concept_figure()),
    "fig1b_architecture": ("half", lambda: diagrams.architecture_figure()),
    "ours_fig_theorem": ("text", lambda: _plots("theorem").theorem_figure(_theorem())),
    "ours_fig_orbit": ("text", lambda: _plots("theorem").orbit_figure(_theorem()["orbit"])),
    "fig_s1_invariants": ("s1", lambda: _plots("invariants").fig_s1_invariants(_load("invariants"))),
    "fig_s2_collapse": ("text", lambda: _plots("collapse").fig_s2_collapse(_load("collapse"))),
    "ours_fig_lstm_tuning": ("text", lambda: _plots("lstm_tuning").fig_lstm_tuning(_load("lstm_tuning"))),
    "fig4_context_probe": ("column", lambda: _plots("context_probe").fig4_context_probe(
        _load("context_probe"), paper=plots.paper_numbers())),
    "fig3_blind_rollout": ("text", lambda: _plots("blind_rollout").fig3_blind_rollout(_load("blind_rollout"))),
    "fig2_action_binding": ("text", lambda: _plots("action_binding").fig2_action_binding(
        _load("action_binding"), paper=plots.paper_numbers())),
    "ours_fig_ratio_curves": ("text", lambda: _plots("action_binding").fig_ratio_curves(_load("action_binding"))),
    "ours_fig_ablations": ("text", lambda: _plots("ablations").fig_s3_ablations(_load("ablations"))),
    "ours_fig_multiverse": ("text", lambda: _plots("multiverse").fig_multiverse(_claims())),
    "ours_fig_predictors": ("text", lambda: _plots("predictors").fig_predictors(_load("predictors"))),
    "ours_fig_belief": ("text", lambda: _plots("belief").fig_belief(_load("belief"))),
    "ours_fig_testbeds": ("text", lambda: _plots("testbeds").fig_testbeds(
        _load("testbeds"), {n: _load(n) for n in ("context_probe", "blind_rollout", "action_binding")})),
    "ours_fig_regime": ("text", lambda: _plots("regime").fig_regime(_load("regime"))),
}

# every model key a figure names, and the model (style-table entry) it is drawn as
BASE = {"uwm": "uwm", "uwm_cf": "uwm", "uwm_teacher": "uwm", "uwm_orbit": "uwm_orbit",
        "lstm": "lstm", "lstm_cf": "lstm", "lstm_mlp": "lstm", "lstm_cf_h12": "lstm", "lstm_cf_h32": "lstm",
        "lstm_cf_h63": "lstm", "lstm_cf_h255": "lstm", "lstm_residual": "lstm_residual",
        "lstm_matched": "lstm_matched", "lstm_cf_matched": "lstm_matched", "gru": "gru", "ortho": "ortho",
        "mlp": "mlp", "supervised": "supervised", "lie": "lie", "transformer": "transformer", "ssm": "ssm",
        "ode": "ode"}
MODELS = ("uwm", "uwm_orbit", "lstm", "lstm_residual", "lstm_matched", "gru", "ortho", "mlp", "supervised",
          "lie", "transformer", "ssm", "ode")
TEACHER = {"uwm_teacher"}


def _names() -> list[tuple[str, str]]:
    """(display name, model key) of every name a legend may use, longest first."""
    out = {}
    for key in BASE:
        out.setdefault(plots.label(key), key)
        if key in plots.PREDICTOR_LABELS:
            out[plots.predictor_label(key)] = key
    return sorted(out.items(), key=lambda kv: -len(kv[0]))


def model_of_label(text: str):
    """The model key a legend label names ("UWM-CF" -> uwm_cf, "GRU (0/10 collapsed)" -> gru), or None."""
    text = " ".join(text.split())
    for name, key in _names():
        if text == name or any(text.startswith(name + sep) for sep in (" (", ", ", " ", ":")):
            return key
    return None


# ------------------------------------------------------------------ colours


def _lab(rgb):
    """CIE L*a*b* (D65) of an sRGB triple in [0, 1]."""
    c = np.asarray(rgb[:3], float)
    c = np.where(c > 0.04045, ((c + 0.055) / 1.055) ** 2.4, c / 12.92)
    xyz = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]) @ c
    xyz /= (0.95047, 1.0, 1.08883)
    f = np.where(xyz > 0.008856, np.cbrt(xyz), 7.787 * xyz + 16 / 116)
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


LOOKS_LIKE = 12.0
"""CIE76 ΔE below which two colours read as the same colour on paper."""
NEUTRAL_CHROMA = 6.0
"""Greys, black and white (chroma below this) are the non-model palette: never a model's colour."""


def _table() -> dict:
    table = getattr(style, "MODEL_STYLES", None)
    if table is None:
        pytest.fail("uwm.style has no MODEL_STYLES table (model -> colour, marker)")
    return table


@functools.lru_cache(maxsize=None)
def _model_labs() -> dict:
    return {m: _lab(to_rgba(s.color)) for m, s in _table().items()}


def _neutral(rgba) -> bool:
    lab = _lab(rgba)
    return rgba[3] == 0 or math.hypot(lab[1], lab[2]) < NEUTRAL_CHROMA


def _nearest_model(rgba):
    """(model, ΔE) of the model colour nearest `rgba`, None for a neutral or far colour."""
    if _neutral(rgba):
        return None
    lab = _lab(rgba)
    m, d = min(((m, float(np.linalg.norm(lab - v))) for m, v in _model_labs().items()), key=lambda x: x[1])
    return (m, d) if d < LOOKS_LIKE else None


def _rgba_list(values):
    if values is None:
        return []
    if isinstance(values, str) or (isinstance(values, tuple) and len(values) in (3, 4) and
                                   all(isinstance(v, (int, float)) for v in values)):
        values = [values]
    out = []
    for v in np.asarray(values, dtype=object) if not isinstance(values, list) else values:
        if isinstance(v, str) and v.lower() == "none":
            continue
        try:
            out.append(to_rgba(v))
        except (ValueError, TypeError):
            continue
    return out


def artist_colours(a) -> list:
    """The colours an artist puts on the page (transparent ones left out)."""
    if isinstance(a, Line2D):
        cols = [a.get_color()] if a.get_linestyle() not in ("None", "", " ", "none") else []
        if a.get_marker() not in (None, "None", "", " ", "none"):
            cols += [a.get_markerfacecolor(), a.get_markeredgecolor()]
        out = _rgba_list(cols)
    elif isinstance(a, Collection):
        out = _rgba_list(list(a.get_facecolors())) + (_rgba_list(list(a.get_edgecolors()))
                                                       if np.any(np.asarray(a.get_linewidths()) > 0) else [])
    elif isinstance(a, Patch):
        out = (_rgba_list([a.get_facecolor()]) if a.get_fill() else []) + (
            _rgba_list([a.get_edgecolor()]) if a.get_linewidth() > 0 else [])
    elif isinstance(a, Text):
        out = _rgba_list([a.get_color()])
    else:
        out = []
    alpha = a.get_alpha()
    return [c for c in out if c[3] * (1.0 if alpha is None else alpha) > 0]


def _model_gid(a):
    gid = a.get_gid()
    return gid[len("model:"):] if isinstance(gid, str) and gid.startswith("model:") else None


# ------------------------------------------------------------------ rendering


@contextmanager
def _recording_texts():
    """Every Text artist drawn while the block runs (Text.draw patched for the duration)."""
    drawn, orig = [], Text.draw

    def draw(self, renderer):
        drawn.append(self)
        return orig(self, renderer)

    Text.draw = draw
    try:
        yield drawn
    finally:
        Text.draw = orig


class Rendered:
    def __init__(self, name):
        self.name = name
        self.slot, build = FIGURES[name]
        style.apply()
        self.fig = build()
        self.fig.set_dpi(DPI)
        canvas = FigureCanvasAgg(self.fig)
        self.renderer = canvas.get_renderer()
        with _recording_texts() as drawn:
            style._freeze_layout(self.fig)  # what save_figure does before saving; it draws once
            if not drawn:  # no layout engine: nothing drawn yet
                self.fig.draw_without_rendering()
        seen, self.texts = set(), []
        for t in drawn:
            if id(t) not in seen and t.get_visible() and t.get_text().strip():
                seen.add(id(t))
                self.texts.append(t)
        tight = self.fig.get_tightbbox(self.renderer)
        pad = getattr(style, "SAVE_PAD", 0.02)  # save_figure's pad_inches
        self.printed = (tight.width + 2 * pad, tight.height + 2 * pad)
        self.scale = SLOTS[self.slot] / self.printed[0]


@functools.lru_cache(maxsize=None)
def rendered(name) -> Rendered:
    return Rendered(name)


def _label(t: Text) -> str:
    return repr(" ".join(t.get_text().split())[:40])


def _corners(t: Text, renderer) -> np.ndarray:
    """The four corners (display px) of a text's box, rotated with the text."""
    box = t.get_window_extent(renderer)
    angle = t.get_rotation() % 180
    if angle in (0.0, 90.0):
        return np.array([[box.x0, box.y0], [box.x1, box.y0], [box.x1, box.y1], [box.x0, box.y1]])
    t.set_rotation(0)
    flat = t.get_window_extent(renderer)
    t.set_rotation(angle)
    w, h, th = flat.width / 2, flat.height / 2, math.radians(angle)
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    c = np.array([(box.x0 + box.x1) / 2, (box.y0 + box.y1) / 2])
    return c + np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) @ rot.T


def _shrink(p: np.ndarray, px: float) -> np.ndarray:
    c = p.mean(0)
    d = p - c
    n = np.linalg.norm(d, axis=1, keepdims=True)
    return c + d * np.clip((n - px) / np.where(n > 0, n, 1), 0, None)


def _overlap(p: np.ndarray, q: np.ndarray) -> bool:
    """Separating-axis test of two convex quadrilaterals."""
    for poly in (p, q):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            a, b = p @ axis, q @ axis
            if a.max() <= b.min() or b.max() <= a.min():
                return False
    return True


# ------------------------------------------------------------------ the checks

NAMES = list(FIGURES)


@pytest.fixture(autouse=True)
def _agg():
    assert matplotlib.get_backend().lower() == "agg"


@pytest.mark.parametrize("name", NAMES)
def test_drawn_at_its_slot_and_within_a_page(name):
    r = rendered(name)
    width, height = r.fig.get_size_inches()
    problems = []
    if abs(width - SLOTS[r.slot]) > 0.01:
        problems.append(f"drawn {width:.2f} in wide for a {r.slot} slot of {SLOTS[r.slot]:.2f} in")
    printed_height = r.printed[1] * r.scale
    if printed_height > MAX_HEIGHT:
        problems.append(f"{printed_height:.1f} in tall at print size: more than a page allows ({MAX_HEIGHT:.1f} in)")
    assert not problems, f"{name}: " + "; ".join(problems)


@pytest.mark.parametrize("name", NAMES)
def test_every_text_at_least_6pt_at_print_size(name):
    r = rendered(name)
    small = sorted({(round(t.get_fontsize() * r.scale, 1), _label(t)) for t in r.texts
                    if t.get_fontsize() * r.scale < MIN_PT - 1e-6})
    assert not small, f"{name}: {len(small)} texts under {MIN_PT:g} pt at print size: " + ", ".join(
        f"{s} pt {txt}" for s, txt in small[:12])


@pytest.mark.parametrize("name", NAMES)
def test_no_text_overlaps_text_or_leaves_the_canvas(name):
    r = rendered(name)
    w, h = r.fig.bbox.width, r.fig.bbox.height
    boxes = [(t, _corners(t, r.renderer)) for t in r.texts]
    outside = [_label(t) for t, p in boxes if p[:, 0].min() < -1 or p[:, 1].min() < -1
               or p[:, 0].max() > w + 1 or p[:, 1].max() > h + 1]
    shrunk = [_shrink(p, 0.5) for _, p in boxes]
    lo = np.array([p.min(0) for p in shrunk]).reshape(-1, 2)
    hi = np.array([p.max(0) for p in shrunk]).reshape(-1, 2)
    near = np.triu((lo[:, None] < hi[None]).all(-1) & (lo[None] < hi[:, None]).all(-1), 1)  # boxes that meet
    pairs = [f"{_label(boxes[i][0])} × {_label(boxes[j][0])}" for i, j in zip(*np.nonzero(near))
             if _overlap(shrunk[i], shrunk[j])]
    assert not outside and not pairs, (f"{name}: {len(outside)} texts leave the canvas {outside[:6]}; "
                                       f"{len(pairs)} text pairs overlap: {pairs[:8]}")


_MATH = re.compile(r"\$[^$]*\$")
_SYMBOLS = re.compile(r"[_‖ΔρστλεθξφΛ]|R²|[A-Za-z][²⁺]")
"""Symbols and code names that have a mathtext form (ΔR², ρ_S, v_t, ‖H1‖, tau_schedule): outside $…$ in a
figure they are literal underscores, unicode stand-ins or names from the code."""


@pytest.mark.parametrize("name", NAMES)
def test_symbols_in_mathtext_and_no_code_names(name):
    r = rendered(name)
    bad = sorted({_label(t) for t in r.texts if _SYMBOLS.search(_MATH.sub("", t.get_text()))})
    assert not bad, f"{name}: {len(bad)} texts with a literal symbol or code name outside mathtext: {bad[:10]}"


def _legends(fig):
    return list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]


def _legend_entries(fig):
    for leg in _legends(fig):
        assert isinstance(leg, Legend)
        for handle, text in zip(leg.legend_handles, leg.texts):
            if handle is not None:
                yield handle, text.get_text()


@pytest.mark.parametrize("name", NAMES)
def test_each_model_in_its_colour_and_no_other_artist_in_a_models(name):
    r = rendered(name)
    table = _table()
    wrong, borrowed = [], []
    in_legends = {id(a) for leg in _legends(r.fig) for a in leg.findobj()}  # judged by their labels below
    for a in r.fig.findobj(lambda x: isinstance(x, (Line2D, Collection, Patch, Text)) and x.get_visible()):
        if id(a) in in_legends:
            continue
        key = _model_gid(a)
        cols = artist_colours(a)
        if key is not None:
            base = BASE.get(key) or style.model_base(key)
            want = to_rgba(table[base].color)[:3]
            off = [c for c in cols if not _neutral(c) and not np.allclose(c[:3], want, atol=2 / 255)]
            if off:
                wrong.append(f"{key} drawn in {matplotlib.colors.to_hex(off[0])}, not {table[base].color}")
            if isinstance(a, Line2D) and a.get_marker() not in (None, "None", "", " ", "none", "|", "_"):
                if a.get_marker() != table[base].marker:
                    wrong.append(f"{key} with marker {a.get_marker()!r}, not {table[base].marker!r}")
                face = to_rgba(a.get_markerfacecolor())
                hollow = face[3] == 0 or np.allclose(face[:3], 1.0)
                if (key in TEACHER) != hollow:
                    wrong.append(f"{key}: {'teacher-forced must be open' if key in TEACHER else 'must be filled'}")
        else:
            for c in cols:
                near = _nearest_model(c)
                if near:
                    what = type(a).__name__ + (f" {_label(a)}" if isinstance(a, Text) else "")
                    borrowed.append(f"{what} in {matplotlib.colors.to_hex(c)} (looks like {near[0]})")
                    break
    for handle, text in _legend_entries(r.fig):
        key = model_of_label(text)
        cols = [c for c in artist_colours(handle) if not _neutral(c)]
        if key is not None:
            want = to_rgba(table[BASE[key]].color)[:3]
            if any(not np.allclose(c[:3], want, atol=2 / 255) for c in cols):
                wrong.append(f"legend {text!r} in {matplotlib.colors.to_hex(cols[0])}, not {table[BASE[key]].color}")
        else:
            near = next((n for n in map(_nearest_model, cols) if n), None)
            if near:
                borrowed.append(f"legend {text!r} in the colour of {near[0]}")
    wrong, borrowed = sorted(set(wrong)), sorted(set(borrowed))
    assert not wrong and not borrowed, (f"{name}: {len(wrong)} model artists off their colour {wrong[:6]}; "
                                        f"{len(borrowed)} other artists in a model's colour {borrowed[:6]}")


def test_one_colour_per_model_and_one_model_per_colour_across_figures():
    seen: dict = {}
    for name in NAMES:
        fig = rendered(name).fig
        for a in fig.findobj(lambda x: _model_gid(x) is not None):
            key = _model_gid(a)
            base = BASE.get(key, key)
            for c in artist_colours(a):
                if not _neutral(c):
                    seen.setdefault(base, {}).setdefault(matplotlib.colors.to_hex(c), set()).add(name)
        for handle, text in _legend_entries(fig):
            key = model_of_label(text)
            if key is not None:
                for c in artist_colours(handle):
                    if not _neutral(c):
                        seen.setdefault(BASE[key], {}).setdefault(matplotlib.colors.to_hex(c), set()).add(name)
    twice = {m: {c: sorted(f) for c, f in cols.items()} for m, cols in seen.items() if len(cols) > 1}
    shared: dict = {}
    for m, cols in seen.items():
        for c, figs in cols.items():
            shared.setdefault(c, {})[m] = sorted(figs)
    shared = {c: ms for c, ms in shared.items() if len(ms) > 1}
    assert not twice and not shared, (f"models drawn in more than one colour: {twice}; "
                                      f"colours that mean more than one model: {shared}")


# ------------------------------------------------------------------ the table itself


def test_style_table_covers_every_model_with_its_own_colour_and_marker():
    table = _table()
    assert set(MODELS) <= set(table), set(MODELS) - set(table)
    colours = [s.color.lower() for s in table.values()]
    markers = [s.marker for s in table.values()]
    assert len(set(colours)) == len(colours) and len(set(markers)) == len(markers)
    assert style.PAPER_MARKER not in markers, "the diamond means the paper's value"
    labs = list(_model_labs().values())
    assert min(np.linalg.norm(a - b) for a, b in itertools.combinations(labs, 2)) >= LOOKS_LIKE
    assert all(not _neutral(to_rgba(c)) for c in colours), "greys are the non-model palette"
    for key, base in BASE.items():
        assert style.model_base(key) == base, key
    assert style.model_style("uwm_teacher")["filled"] is False and style.model_style("uwm_cf")["filled"] is True


def test_model_palette_is_not_the_default_colour_cycle():
    style.apply()
    cycle = [to_rgba(c) for c in matplotlib.rcParams["axes.prop_cycle"].by_key().get("color", [])]
    assert cycle and not [c for c in cycle if _nearest_model(c)], "an untagged line would take a model's colour"


def test_page_geometry_is_the_papers():
    assert style.TEXT_WIDTH == pytest.approx(TEXT_WIDTH, abs=1e-3)
    assert style.COLUMN_WIDTH == pytest.approx(COLUMN_WIDTH, abs=1e-3)
    assert style.MIN_FONT_SIZE >= MIN_PT
