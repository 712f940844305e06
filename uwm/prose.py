"""Shared helpers of every experiment's `prose` module: Markdown built from data.

Each experiment's narrative cells that state numbers live in `uwm/experiments/<name>/prose.py`:
each function takes the loaded data dict of one experiment (``experiments.load``) and returns
a Markdown string; notebooks display it with ``IPython.display.Markdown``. Means and stds are
computed from the per-seed rows (sample std, ddof = 1), like the figures and tables
(``uwm.plots``). The paper's own numbers are quoted in the notebooks' prose and compared in
the audit (``uwm.audit``), not here. This module holds what they share: the profile and probe
notes, Markdown tables and the caption rule.
"""
from __future__ import annotations

import functools

from . import numbers, schemas
from . import plots as P


SMOKE_WARNING = "**Smoke profile: smoke-profile numbers prove only that the code runs.**"


# --------------------------------------------------------------------------- helpers

_pm = functools.partial(numbers.pm, empty="n/a")
"""Mean ± std of the finite values, "n/a" when there is none."""


def _mean(values) -> float:
    return numbers.mean_std(values, missing="refuse")[0]


def _bullets(lines) -> str:
    return "\n".join(f"- {x}" for x in lines if x)


def _join(items) -> str:
    items = list(items)
    return ", ".join(items[:-1]) + f" and {items[-1]}" if len(items) > 1 else "".join(items)


def _steps(data) -> int | None:
    cfg = data.get("config") or {}
    for v in [cfg, *cfg.values()]:
        if isinstance(v, dict) and isinstance(v.get("steps"), int):
            return v["steps"]
    return None


def _data_seeds(data: dict) -> list:
    """The seeds of the data: those of its per-seed rows (`plots._seeds`), else the file's
    top-level `seeds` (a file without per-seed rows, such as the multiverse's, keeps them there)."""
    return P._seeds(data) or list(data.get("seeds") or [])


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


# As in the plots: text built from data refuses bad values instead of writing around them.
schemas.guard_module(globals())
