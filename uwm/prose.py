"""Shared helpers of every experiment's `prose` module: Markdown built from data.

Each experiment's narrative cells that state numbers live in `uwm/experiments/<name>/prose.py`:
each function takes the loaded data dict of one experiment (``experiments.load``) and returns
a Markdown string; notebooks display it with ``IPython.display.Markdown``. Means and stds are
computed from the per-seed rows (sample std, ddof = 1), like the figures and tables
(``uwm.plots``). The paper's own numbers are quoted in the notebooks' prose and compared in
the audit (``uwm.audit``), not here. This module holds what they share: the profile and probe
notes, Markdown tables, the caption rule (`captioner` gives each experiment its `caption`) and
the notebooks' table cell (`show_table`).
"""
from __future__ import annotations

import functools

from . import numbers, schemas, style
from . import plots as P


SMOKE_WARNING = "**Smoke profile: smoke-profile numbers prove only that the code runs.**"


# --------------------------------------------------------------------------- helpers

pm = functools.partial(numbers.pm, empty="n/a")
"""Mean ± std of the finite values, "n/a" when there is none."""


def mean(values) -> float:
    """The mean of every value; a missing or non-finite one raises (never skipped)."""
    return numbers.mean_std(values, missing="refuse")[0]


def bullets(lines) -> str:
    """A Markdown bullet list of the non-empty lines."""
    return "\n".join(f"- {x}" for x in lines if x)


def join_and(items) -> str:
    """"a, b and c": the items joined as a sentence lists them."""
    items = list(items)
    return ", ".join(items[:-1]) + f" and {items[-1]}" if len(items) > 1 else "".join(items)


def _steps(data) -> int | None:
    cfg = data.get("config") or {}
    for v in [cfg, *cfg.values()]:
        if isinstance(v, dict) and isinstance(v.get("steps"), int):
            return v["steps"]
    return None


def _data_seeds(data: dict) -> list:
    """The seeds of the data: those of its per-seed rows (`plots.row_seeds`), else the file's
    top-level `seeds` (a file without per-seed rows, such as the multiverse's, keeps them there)."""
    return P.row_seeds(data) or list(data.get("seeds") or [])


@schemas.guarded
def profile_note(data: dict) -> str:
    """Which profile, seeds and budget produced the data (a bold warning for smoke)."""
    prof = data.get("profile", "unknown")
    seeds = _data_seeds(data)
    steps = _steps(data)
    cmd = (data.get("provenance") or {}).get("command")
    shown = (f"seed{'s' if len(seeds) > 1 else ''} {', '.join(str(x) for x in seeds)}" if seeds
             else "seeds not recorded")
    s = (f"Data: `{data.get('experiment', '?')}`, profile `{prof}`, {shown}"
         + (f", {steps} training steps" if steps else "") + (f" (`{cmd}`)." if cmd else "."))
    return f"{SMOKE_WARNING} {s}" if prof == "smoke" else s


@schemas.guarded
def probe_note(data: dict) -> str:
    """Which probe / readout (and regularisation strength), on how many examples, predicting what."""
    cfg = data.get("config") or {}
    parts = []
    for key, what in (("probe", "regression probe"), ("readout", "classification readout")):
        if cfg.get(key):
            parts.append(f"{what} `{cfg[key]}`")
    out = ("Probes: " + "; ".join(parts) + " (features standardised before the penalised fit)"
           if parts else "Probe settings are not recorded in the data")
    if cfg.get("n_train") or cfg.get("n_eval"):
        out += f"; fitted on {cfg.get('n_train', '?')} examples, scored on {cfg.get('n_eval', '?')} held-out ones"
    if cfg.get("window"):
        out += f"; context window {cfg['window']} steps"
    if cfg.get("probe_target"):
        out += f"; target: {cfg['probe_target']}"
    return out + "."


def table(header, rows, caption: str = "") -> str:
    """A table builder's (header, rows) as a Markdown pipe table, for display in a notebook."""
    esc = [[str(c).replace("|", r"\|") for c in r] for r in [header, *rows]]
    out = [f"**{caption}**", ""] if caption else []
    out.append("| " + " | ".join(esc[0]) + " |")
    out.append("|" + "|".join("---" for _ in header) + "|")
    out += ["| " + " | ".join(r) + " |" for r in esc[1:]]
    return "\n".join(out)


def n_seeds(n: int) -> str:
    """"1 seed", "10 seeds"."""
    return f"{n} seed{'' if n == 1 else 's'}"


def caption(template: str, data: dict, table=None) -> str:
    """A table's caption from its experiment's template, with the seed count (and rule, steps)
    from the data; `table` is the table's builder (a `plots.paper_vs_all` table says so)."""
    n = len(_data_seeds(data))
    text = template.format(n=n, seeds=n_seeds(n),
                           rule=data.get("rule", "collapse rule not recorded"),
                           steps=(data.get("config") or {}).get("n_steps", "the"))
    if "mean ± std" in text:
        text += " In brackets: the 95 % bootstrap interval of the mean over seeds."
    if getattr(table, "paper_vs_all", False):
        text += " Each value column on the paper's seeds, then on all seeds of the data."
    return text


def captioner(captions: dict, plots=None):
    """An experiment's `caption(name, data)`: the caption of its table or figure `name`, from its
    template in `captions` (the experiment's words; empty when it has none) by the rule of
    `caption`. `plots`: the experiment's plots module, where the builder called `name`, if any,
    tells a paper-matched table (`plots.paper_vs_all`)."""
    def experiment_caption(name: str, data: dict) -> str:
        """The caption of table or figure `name` of this experiment, with the seed count from the data."""
        return caption(captions.get(name, ""), data, getattr(plots, name, None))

    return experiment_caption


def show_table(name: str, contents, figures_dir, caption: str = "", after: str = ""):
    """A notebook's table cell: write table `name` from a builder's `contents`, its (header,
    rows), into `figures_dir` (`style.write_table`, the best cells of the paper's tables in bold,
    `plots.best_cells`) and return what the cell shows, an `IPython.display.Markdown` of the
    captioned table (`table`), followed by the Markdown `after` when there is one."""
    from IPython.display import Markdown  # a notebook's display class: imported only where one is shown

    header, rows = contents
    style.write_table(name, header, rows, figures_dir, caption, bold=P.best_cells(name, header, rows))
    text = table(header, rows, caption)
    return Markdown(text + "\n\n" + after if after else text)
