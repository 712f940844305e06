"""The audit written out: claims.md / claims.json, the README's results and cost blocks, the
notebooks' sections, and `python -m uwm audit`."""
from __future__ import annotations

import json
import logging
from pathlib import Path

from .. import datafile, experiments, paths, provenance
from ..prose import n_seeds as _seeds
from .. import stats as ustats
from .rules import fmt, MARKERS, NO_DATA, NOT_REPRODUCED, REPRODUCED, SMOKE, VERDICTS
from .rules_ours import OURS_WORDS
from .evaluation import json_safe, claims, ledger, NOTEBOOK_CLAIMS, paper_checks


def is_ours(c: dict) -> bool:
    """One of our own claims (docs/protocol.md §10), not one of the paper's."""
    return str(c.get("id", "")).startswith("ours-")


def word(c: dict, verdict: str | None = None) -> str:
    """A verdict as it reads: the paper's vocabulary, or holds / partly / does not hold for ours."""
    v = c["verdict"] if verdict is None else verdict
    return OURS_WORDS.get(v, v) if is_ours(c) else v


def published(claims: list[dict]) -> list[dict]:
    """The claims as claims.json and `audit --json` give them: each also says whose claim it is
    (`source`: paper or ours) and how its verdicts read (`reads`, `reads_paper_seeds`,
    `reads_all_seeds`), since our claims' verdicts read holds / partly / does not hold."""
    out = []
    for c in json_safe(claims):
        c = {**c, "source": "ours" if is_ours(c) else "paper", "reads": word(c)}
        for key in ("verdict_paper_seeds", "verdict_all_seeds"):
            if key in c:
                c[key.replace("verdict", "reads")] = word(c, c[key])
        out.append(c)
    return out


# =============================================================================== output

def _cell(s) -> str:
    return " ".join(str(s).split()).replace("|", "\\|")


def _verdict_cell(c: dict) -> str:
    v = f"**{word(c)}**"
    return f"{v}: {_cell(c['reason'])}" if c.get("reason") and c["verdict"] != SMOKE else v


def _common(counts) -> int | None:
    """The most common non-zero count; on a tie, the largest (a table holding a one-seed check
    and a ten-seed claim is headed by the ten seeds, the check noted as one seed)."""
    counts = [n for n in counts if n]
    return max(set(counts), key=lambda n: (counts.count(n), n)) if counts else None


def _n_note(n, common) -> str:
    return f" ({_seeds(n)})" if n and n != common else ""


def _paper_note(c: dict, common) -> str:
    """The seed note of a claim's verdict on the paper's seeds: its count when it differs from
    the column's; a claim with per-seed data but none of the paper's seeds (the theorem check's
    one generator seed) is judged on all its data, and says so."""
    k, n = len(c.get("paper_seeds", [])), c.get("n_seeds")
    if not k and n:
        return f" (on all its data: {_seeds(n)})"
    return _n_note(k, common)


def _header(what: str, n) -> str:
    """"verdict (paper's 3 seeds)", "verdict (all 1 seed)"; without a count when no claim has one."""
    return f"verdict ({what} {_seeds(n)})" if n else f"verdict ({what} seeds)"


def _stability_cell(c: dict) -> str:
    st = c.get("stability")
    if st is None:
        return f"— ({_cell(c['stability_note'])})" if c.get("stability_note") else "—"
    text = f"{st:.2f}" + (" **fragile**" if c.get("fragile") else "")
    return text + (f" ({_cell(c['stability_note'])})" if c.get("stability_note") else
                   f" ({c['stability_subsets']} subsets)")


def _interval_cell(c: dict) -> str:
    iv = c.get("interval")
    if not iv:
        return "—"
    where = "" if iv.get("paper_inside") is None else (" (paper inside)" if iv["paper_inside"] else " (paper outside)")
    return (f"{_cell(iv['statistic'])}: {fmt(iv['mean'])} [{fmt(iv['low'])}, "
            f"{fmt(iv['high'])}], {iv['method']}, {iv['n']} seeds; paper {fmt(iv['paper'])}{where}")


def seed_columns(claims: list[dict]) -> tuple[int | None, int | None]:
    """The most common number of paper's seeds and of all seeds over the claims (the headers)."""
    return (_common([len(c.get("paper_seeds", [])) for c in claims]),
            _common([c.get("n_seeds") for c in claims]))


def _holds_cell(c: dict) -> str:
    h = c.get("holds_in")
    if not h:
        return "—"
    return f"{h['reproduced']} of {h['tried']}"


def _regime_cell(c: dict) -> str:
    """The claim's verdict in the regime search's calibrated universe, beside the default's on the same seeds."""
    r = (c.get("holds_in") or {}).get("regime")
    if not r:
        return "—"
    return f"**{r['verdict']}** (default: {r['default_verdict']})"


def markdown(claims: list[dict], rules: bool = True) -> str:
    """The claims tables (Markdown): the paper's claims (`paper_markdown`), then ours
    (`ours_markdown`) when there are any."""
    paper, ours = [c for c in claims if not is_ours(c)], [c for c in claims if is_ours(c)]
    out = paper_markdown(paper, rules) if paper else ""
    if ours:
        out += ("\n" if out else "") + ("**Beyond the paper: our own claims** (rules fixed before their runs, "
                                        "docs/protocol.md §10; verdicts: holds, partly, does not hold).\n\n"
                                        + ours_markdown(ours, rules))
    return out


def ours_markdown(claims: list[dict], rules: bool = True) -> str:
    """Our claims: id, claim, ours, rule, the verdict on all seeds and its stability over 3-seed
    subsets (no paper value, so no paper's-seeds verdict and no interval against it)."""
    _, n = seed_columns(claims)
    cols = ["id", "claim", "ours"] + (["rule"] if rules else []) + [_header("all", n), "stability"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for c in claims:
        cells = [f"`{c['id']}`", _cell(c["claim"]), _cell(c["ours"]["text"])]
        cells += [_cell(c["rule"])] if rules else []
        cells += [f"{_verdict_cell(c)}{_n_note(c.get('n_seeds'), n)}", _stability_cell(c)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def paper_markdown(claims: list[dict], rules: bool = True) -> str:
    """The paper's claims table (Markdown): id, claim, paper, ours, rule, the verdict on the
    paper's seeds and on all seeds, its stability over 3-seed subsets, in how many universes of
    the multiverse it is reproduced, and the 95 % interval of the claim's statistic against the
    paper's value. Without the rule and interval columns when `rules` is False (the README's
    compact table)."""
    k, n = seed_columns(claims)
    regime = [len(r["seeds"]) for c in claims if (r := (c.get("holds_in") or {}).get("regime"))]
    cols = (["id", "claim", "paper", "ours"] + (["rule"] if rules else [])
            + [_header("paper's", k), _header("all", n), "stability", "holds in"]
            + ([f"authors' regime ({_common(regime)} seeds)"] if regime else [])
            + (["95 % interval vs paper"] if rules else []))
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for c in claims:
        paper_v = c.get("verdict_paper_seeds", c["verdict"])
        cells = [f"`{c['id']}`", _cell(c["claim"]), _cell(c["paper"]["text"]), _cell(c["ours"]["text"])]
        cells += [_cell(c["rule"])] if rules else []
        cells += [f"**{paper_v}**{_paper_note(c, k)}",
                  f"{_verdict_cell(c)}{_n_note(c.get('n_seeds'), n)}", _stability_cell(c), _holds_cell(c)]
        cells += [_regime_cell(c)] if regime else []
        cells += [_interval_cell(c)] if rules else []
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


_RANK = {NOT_REPRODUCED: 0, "partly": 1, REPRODUCED: 2, "does not hold": 0, "holds": 2}


def regime_markdown(claims: list[dict]) -> str:
    """Every claim's verdict in the regime search's calibrated universe beside the default's on
    the same reporting seeds (the claims the calibrated universe's experiments carry), then which
    differences the reading makes: the claims that reproduce only there, the ones it improves, the
    ones it leaves alone and the ones it makes worse."""
    judged = [(c, c["holds_in"]["regime"]) for c in claims if (c.get("holds_in") or {}).get("regime")]
    if not judged:
        return ("No claim has a verdict in the authors'-regime reading: `data/regime.json` is absent or "
                "holds no calibrated universe (notebook 11).\n")
    r0 = judged[0][1]
    lines = [f"Each claim's rule, unchanged, in the universe `{r0['label']}` (the regime search's reading, "
             f"notebook 11) on {_seeds(len(r0['seeds']))}, beside the default universe on the same seeds. "
             "Claims whose evidence that universe does not recompute are not listed.", "",
             "| id | claim | default | authors' regime |", "|---|---|---|---|"]
    for c, r in judged:
        stat = ""
        if "mean" in r and "default_mean" in r:
            stat = (f" ({_cell(str(r.get('statistic', '')))}: {fmt(r['default_mean'])} → "
                    f"{fmt(r['mean'])})")
        lines.append(f"| `{c['id']}` | {_cell(c['claim'])} | **{r['default_verdict']}** | **{r['verdict']}**{stat} |")
    rank = lambda v: _RANK.get(v, -1)  # noqa: E731
    d, g = (lambda r: rank(r["default_verdict"])), (lambda r: rank(r["verdict"]))  # noqa: E731
    groups = {
        "not reproduced in full by default, reproduced in the authors'-regime reading (the regime explains them)":
            [c for c, r in judged if d(r) < 2 <= g(r)],
        "not reproduced in full in either, closer in that reading": [c for c, r in judged if d(r) < g(r) < 2],
        "not reproduced in full in either, no closer (the regime does not explain them)":
            [c for c, r in judged if g(r) <= d(r) < 2],
        "reproduced in both": [c for c, r in judged if d(r) == 2 and g(r) == 2],
        "reproduced by default only": [c for c, r in judged if g(r) < d(r) == 2],
    }
    ids = lambda cs: ", ".join(f"`{c['id']}`" for c in cs) or "none"  # noqa: E731
    lines += [""] + [f"- {what}: {ids(cs)}" for what, cs in groups.items()]
    return "\n".join(lines) + "\n"


def robustness_markdown(claims: list[dict]) -> str:
    """Which verdicts are fragile (stability below `uwm.stats.FRAGILE` over 3-seed subsets), which
    `not reproduced` ones are robust, and where the paper's seeds and all seeds disagree."""
    k = ustats.SUBSET_SIZE
    judged = [c for c in claims if c.get("stability") is not None and c["verdict"] not in (NO_DATA, SMOKE)]
    fragile = [c for c in judged if c.get("fragile")]
    robust_not = [c for c in judged if not c.get("fragile") and c["verdict"] == NOT_REPRODUCED
                  and c.get("stability_subsets", 0) > 1 and not is_ours(c)]
    # our claims have no paper seeds to differ on
    differ = [c for c in claims if c.get("verdict_paper_seeds", c["verdict"]) != c["verdict"] and not is_ours(c)]
    trivial = [c for c in judged if c.get("stability_subsets") == 1]
    ids = lambda cs: ", ".join(f"`{c['id']}`" for c in cs) or "none"  # noqa: E731
    lines = [f"**Verdict stability** (the share of {k}-seed subsets of the reporting seeds whose verdict is the "
             f"all-seeds verdict; below {ustats.FRAGILE:g} is fragile): {len(judged)} claims resampled.", "",
             f"- fragile: {ids(fragile)}" + (f" (of them reproduced: {ids([c for c in fragile if c['verdict'] == REPRODUCED])})"
                                            if fragile else ""),
             f"- `not reproduced` and not fragile over more than one subset: {ids(robust_not)}",
             f"- verdict on the paper's seeds differs from the verdict on all seeds: {ids(differ)}"]
    if trivial:
        lines.append(f"- {len(trivial)} of them have only {k} reporting seeds, so their one subset is all the "
                     f"data and the stability 1 says nothing yet: {ids(trivial)}")
    return "\n".join(lines) + "\n"


def profiles(claims: list[dict]) -> list[str]:
    """The data profiles the claims were computed from (no-data rows excluded)."""
    return sorted({p for c in claims for p in c["profile"].split("+") if p not in ("—", "")})


def summary_line(claims: list[dict]) -> str:
    """One line: the data profile and the verdict counts."""
    paper, ours = [c for c in claims if not is_ours(c)], [c for c in claims if is_ours(c)]
    prof = profiles(claims)
    shown = ", ".join(prof) if prof else "none (no data files)"
    parts = []
    for group, what in ((paper, "claim{} of the paper"), (ours, "of our own")):
        if group:
            what = what.format("" if len(group) == 1 else "s")
            counts = {v: sum(c["verdict"] == v for c in group) for v in VERDICTS}
            plural = {"holds": "hold", "does not hold": "do not hold"}
            parts.append(f"{len(group)} {what}: " + ", ".join(
                f"{n} {plural.get(word(group[0], v), word(group[0], v)) if n > 1 else word(group[0], v)}"
                for v, n in counts.items() if n))
    line = f"Data profile: **{shown}**. " + "; ".join(parts) + "."
    if "smoke" in prof:
        line += (" Smoke-profile data are a pipeline check with tiny budgets: their claims are marked "
                 f"`{SMOKE}` and none is reported as a reproduction.")
    return line


def section(notebook: str, data_dir="data") -> str:
    """Markdown for the closing cell of an experiment notebook: its claims' rows of the audit."""
    if notebook not in NOTEBOOK_CLAIMS:
        raise ValueError(f"unknown notebook {notebook!r}; known: {', '.join(NOTEBOOK_CLAIMS)}")
    cl = claims(data_dir, ids=NOTEBOOK_CLAIMS[notebook])
    return (f"**Claim audit** (rules and every claim: notebook 10). {summary_line(cl)}\n\n" + markdown(cl))


def rung_markdown(claims: list[dict], rung: str) -> str:
    """One ladder rung: the claim, verdict and reason, its supporting claims and their numbers."""
    by = {c["id"]: c for c in claims}
    r = by[rung]
    lines = [f"**{rung}: {r['claim']}.** Paper: {r['paper']['text']}.",
             "", f"Verdict: {_verdict_cell(r)}.", "", f"Rule: {r['rule']}", ""]
    sub = [by[s] for s in r.get("supports", []) if s in by]
    if "check" in r:
        lines += [f"Implementation check: {r['check']}", ""]
    if sub:
        lines.append(markdown(sub))
    rows = [x for s in sub for x in s.get("comparison", [])]
    if rows:
        lines += ["| quantity | paper | ours | 95 % interval | seeds | ours − paper |", "|---|---|---|---|---|---|"]
        for x in rows:
            ours = fmt(x["ours_mean"]) + (f" ± {fmt(x['ours_std'])}"
                                                  if x.get("ours_std") is not None else "")
            iv = x.get("interval") or {}
            ci = (f"[{fmt(iv['low'])}, {fmt(iv['high'])}] ({iv['method']})"
                  if iv.get("low") is not None else "—")
            lines.append(f"| {_cell(x['quantity'])} | {_cell(x['paper'])} | {ours} | {ci} | {x['n_seeds']} | "
                         f"{fmt(x['difference'])} |")
        lines.append("")
    return "\n".join(lines)


def ledger_markdown(reference_dir=None) -> str:
    """The missing-evidence ledger and the paper-internal checks, as Markdown."""
    lines = ["**What the authors' published material lacks** (facts about their public repository, protocol §6):", ""]
    lines += [f"- {x}" for x in ledger(reference_dir)]
    lines += ["", "**The paper's numbers checked against each other** (recomputed from data/paper_reported.json):", ""]
    for c in paper_checks(reference_dir):
        mark = {True: "consistent", False: "**inconsistent**", None: "note"}[c["consistent"]]
        lines.append(f"- {c['check']}: {c['result']} ({mark}).")
    return "\n".join(lines) + "\n"


def results_markdown(claims: list[dict], reference_dir=None, rules: bool = True) -> str:
    """`figures/claims.md` (rules: True) and the README results section (rules: False, a compact
    table pointing to the rules): intro line, claims table, ledger."""
    where = "" if rules else ("The rule behind each verdict is in [`figures/claims.md`](figures/claims.md) "
                              "and [notebook 10](notebooks/executed/10_claim_audit.ipynb). ")
    return ("Generated by `notebooks/10_claim_audit` (`python -m uwm audit`) from the data files and the paper's "
            "numbers in `data/paper_reported.json`; do not edit by hand. " + summary_line(claims) + " " + where
            + "\n\n" + markdown(claims, rules=rules) + "\n" + robustness_markdown(claims) + "\n"
            + ledger_markdown(reference_dir))


def write_outputs(claims: list[dict], figures_dir) -> list[Path]:
    """Write `claims.md` and `claims.json` (a list of objects) into `figures_dir`, atomically."""
    figures_dir = Path(figures_dir)
    md = provenance.atomic_write_text(figures_dir / "claims.md", results_markdown(claims))
    js = provenance.atomic_write_json(figures_dir / "claims.json", published(claims))
    return [md, js]


def is_committed(data_dir) -> bool:
    """True when `data_dir` is the committed `data/` folder (the only data the README shows)."""
    try:
        return Path(data_dir).resolve() == paths.DATA.resolve()
    except OSError:
        return False


def replace_readme_block(markers: tuple[str, str], body: str, readme_path=paths.README) -> Path:
    """Replace the text between one pair of `markers` in the README, atomically; the rest is untouched."""
    path = Path(readme_path)
    text = path.read_text(encoding="utf-8")
    start, end = markers
    i, j = text.find(start), text.find(end)
    if i < 0 or j < 0 or j < i or text.count(start) != 1 or text.count(end) != 1:
        raise ValueError(f"{datafile.display_path(path)} needs exactly one {start} ... {end} pair")
    new = text[: i + len(start)] + "\n" + body + text[j:]
    if new != text:
        provenance.atomic_write_text(path, new)
    return path


def update_readme(claims: list[dict], readme_path=paths.README) -> Path:
    """Regenerate the README's results section (between `MARKERS`), atomically; the rest is untouched.

    Refuses smoke-profile claims: the README shows the committed paper-profile data only."""
    if "smoke" in profiles(claims):
        raise ValueError("refusing to write smoke-profile claims into the README")
    return replace_readme_block(MARKERS, results_markdown(claims, rules=False), readme_path)


COST_MARKERS = ("<!-- cost:start -->", "<!-- cost:end -->")


def cost_markdown(data_dir) -> str:
    """What retraining cost on the machine that wrote `data_dir`: `runs.json` (`make data`) and
    `bench.json` (`make bench`). Says so when either is missing."""
    data_dir = Path(data_dir)
    out = []
    runs = _read_optional(data_dir, "runs")
    if runs:
        sm, pv = runs["summary"], runs["provenance"]
        walls = sm.get("experiment_wall_time_s", {})
        first = [k for k in experiments.VALIDATION if k in walls]  # they train, on the validation seeds
        per = ", ".join(f"{k} {v:.0f} s" for k, v in walls.items() if k not in first)
        if first:
            per += ("; before all that, the validation experiments, which train on the validation seeds: "
                    + ", ".join(f"{k} {walls[k]:.0f} s" for k in first))
        sizes = [r.get("ensemble_size", 1) for r in runs.get("rows", [])]
        ens = sum(1 for n in sizes if n > 1)
        out.append(f"- `make data` ({pv['command']}, git {pv['git_commit']}): {sm['runs']} training runs"
                   + (f" ({ens} of them in ensembles)" if ens else "") + ", "
                   f"{sm['trained']} trained and {sm['cached']} found in the run cache"
                   + (" (empty at the start)" if sm.get("cache_empty_at_start") else "")
                   + (f"; {sm['diverged']} more runs of the search diverged and left no record"
                      if sm.get("diverged") else "")
                   + (f", on a machine with {sm['cpu_count']} CPUs" if sm.get("cpu_count") else "")
                   + f": **{sm['wall_time_s'] / 60:.1f} min** wall in all, of which "
                   f"{sm['training_wall_time_s'] / 60:.1f} min training (the runs' own times add up to "
                   f"{sm['training_time_s_summed'] / 60:.1f} min on one core each) and then each experiment's "
                   f"evaluation from the cache: {per}.")
    else:
        out.append("- No `runs.json` here: `make data` writes it (runs, cache hits, wall time).")
    bench = _read_optional(data_dir, "bench")
    if bench:
        m, cfg = bench["median"], bench["config"]
        out.append(f"- One training step (`make bench`, batch {cfg['batch']}, context {cfg['context']}, "
                   f"k = {cfg['k']}, {cfg['threads']} thread, median of {cfg['repeats']}): UWM-JEPA "
                   f"{m['uwm_ms_per_step']:.2f} ms, LSTM-JEPA {m['lstm_ms_per_step']:.2f} ms, ratio "
                   f"**{m['ratio_uwm_over_lstm']:.2f}**; a 30-step blind rollout of "
                   f"{cfg['rollout_states']} states {m['uwm_ms_per_rollout30']:.2f} ms.")
        ph = bench.get("phases_ms")
        if ph:
            top = sorted(ph["uwm"], key=lambda k: -ph["uwm"][k])[:3]
            out.append("- Where UWM-JEPA's step goes (ms, UWM / LSTM): "
                       + ", ".join(f"{k} {ph['uwm'][k]:.2f} / {ph['lstm'][k]:.2f}" for k in top) + ".")
        ens = bench.get("ensemble") or []
        if ens:
            per = {}
            for r in ens:
                per.setdefault(r["model"], {})[r["size"]] = r["ms_per_run_step"]
            out.append("- Per run in an ensemble (ms per run-step, and the share of a lone run's): " + "; ".join(
                f"{BENCH_NAMES.get(m, m)} " + ", ".join(
                    f"S = {n}: {v:.2f} ({v / sizes[1]:.2f}×)" if 1 in sizes else f"S = {n}: {v:.2f}"
                    for n, v in sorted(sizes.items())) for m, sizes in per.items()) + ".")
    else:
        out.append("- No `bench.json` here: `make bench` writes it.")
    return "\n".join(out) + "\n"


BENCH_NAMES = {"uwm": "UWM-JEPA", "lstm": "LSTM-JEPA", "supervised_b64": "the supervised control (batch 64)",
               "lstm_h255": "LSTM-JEPA at hidden 255"}
"""How the cost block names the bench's kinds (`uwm.bench.ENSEMBLE_KINDS`)."""


def _read_optional(data_dir: Path, name: str) -> dict | None:
    """`name.json` of the cost section, validated like every data file (`datafile.load`); None
    only when it does not exist (the section says so). A file that exists but is refused raises
    its one-sentence `DataFileError`: a broken file is never reported as a missing one."""
    try:
        return datafile.load(name, data_dir)
    except datafile.DataFileError as e:
        if e.absent:
            return None
        raise


def main(data_dir="data", as_json=False, strict=False, figures_dir=None) -> int:
    """`python -m uwm audit`: print the table (or JSON), optionally write claims.md/json.

    Returns 1 under `strict` when any claim is `not reproduced`, else 0. An evidence file that
    exists but is refused, or on which a rule stops, raises `DataFileError` / `AuditError` (one
    sentence) before anything is printed or written; the CLI prints it and exits with 2."""
    cl = claims(data_dir)
    if as_json:
        print(json.dumps(published(cl), indent=1, ensure_ascii=False))
    else:
        print(f"Claim audit of {datafile.display_path(Path(data_dir))}. {summary_line(cl)}\n")
        print(markdown(cl))
    if figures_dir is not None:
        for p in write_outputs(cl, figures_dir):
            logging.getLogger(__name__).info("wrote %s", datafile.display_path(p))
    if strict and any(c["verdict"] == NOT_REPRODUCED for c in cl):
        return 1
    return 0
