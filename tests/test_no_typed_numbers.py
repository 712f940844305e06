"""No result typed by hand: the README (outside its generated results section), the notebooks'
markdown cells, CONTRIBUTING.md and the documents in docs/ may state a number only when it is

1. one of the paper's numbers in `data/paper_reported.json` (exactly, or rounded as quoted), in a
   paragraph that says whose it is (mentions the paper, the authors, "reported" or the claim
   under test); or
2. a configuration constant of the package: an integer up to the largest probe horizon (counts,
   horizons, dimensions, the figure / table / notebook numbering), a seed, a profile budget
   (`uwm.experiments.PROFILES`), a default of the configuration dataclasses (and 1/d for the
   density-matrix dimensions d: the maximally mixed state), or a constant of an experiment
   module (ablation grid, horizons, rollout steps, the collapse rule's thresholds, the
   vector-protocol search's trial counts), a threshold a claim's rule compares against (read from
   the rules' code in `uwm/experiments/*/claims.py`), a setting of `uwm.stats` (the intervals'
   confidence in percent, the subset size, the fragility threshold) or of `uwm.numbers` (where
   the notation turns scientific).

Our own results are never typed: they reach the reader through generated text (the README's
results section, notebook outputs). Code (fenced blocks, `inline code`), URLs and cross-references
(§4.5, Fig. 3, Table S2, notebook 05) are not statements of results and are skipped.
"""
from __future__ import annotations

import ast
import dataclasses
import json
import math
import re

import pytest

from uwm import audit, paths
from uwm.audit import findings
from uwm import numbers as unumbers
from uwm import stats as ustats

SUPERSCRIPT = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻", "0123456789-")
SCI = re.compile(r"(\d+(?:\.\d+)?)\s*[×x·]\s*10\s*(?:\^\s*\{?\s*([-−]?\d+)\s*\}?|([⁻⁰¹²³⁴⁵⁶⁷⁸⁹]+))")
REFERENCE = re.compile(
    r"(§\s*S?\d+(?:\.\d+)*|\b(?:Figs?\.|Figures?|Tables?|Sections?|Eqs?\.|Theorem|Corollary|Supplement|"
    r"rungs?|rows?|notebooks?|issue)\s+S?\d+(?:\.\d+)?[a-zA-Z]?)((?:\s*(?:[–—-]|,|and|&|or)\s*S?\d+(?:\.\d+)?[a-zA-Z]?)*)")
NUMBER = re.compile(r"(?<![\w.\d])(\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)(?![\w]|\.\d)")
CODE = re.compile(r"```.*?```|`[^`\n]*`", re.S)
URL = re.compile(r"https?://\S+|\]\([^)]*\)")
OWNER = re.compile(r"paper|authors|reported|claim", re.I)


def _leaves(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _leaves(v)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            yield from _leaves(v)
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield float(obj)


def paper_numbers() -> set[float]:
    obj = json.loads((paths.DATA / "paper_reported.json").read_text(encoding="utf-8"))
    return {abs(v) for r in obj["rows"] for k, val in r.items() if k not in ("id",) for v in _leaves(val)}


def config_constants() -> set[float]:
    from uwm import experiments, probes, profiles
    from uwm.experiments.ablations import compute as ablations
    from uwm.experiments.belief import compute as belief
    from uwm.experiments.blind_rollout import compute as blind_rollout
    from uwm.experiments.collapse import compute as collapse
    from uwm.experiments.invariants import compute as invariants
    from uwm.experiments.lstm_tuning import compute as lstm_tuning
    from uwm.train import TrainConfig

    out = {float(n) for n in range(0, max(blind_rollout.HORIZONS) + 1)}
    out |= {float(s) for s in profiles.PAPER_SEEDS_3 + profiles.PAPER_SEEDS_5}
    out |= {float(s) for s in experiments.REPORTING_SEEDS + experiments.VALIDATION_SEEDS}
    out |= {100 * ustats.CONFIDENCE, ustats.FRAGILE, float(ustats.SUBSET_SIZE)}  # the statistics' settings
    out |= {float(math.comb(len(experiments.REPORTING_SEEDS), ustats.SUBSET_SIZE))}  # how many subsets that makes
    for prof in experiments.PROFILES.values():
        out |= set(_leaves([v for v in dataclasses.asdict(prof).values()]))
    cfg = TrainConfig().to_dict()
    out |= set(_leaves(cfg))
    out |= {1 / cfg["uwm"]["d_sys"], 1 / (cfg["uwm"]["d_sys"] * cfg["uwm"]["d_env"])}
    out |= set(_leaves([ablations.TUNING, ablations.SUPERVISED_HIDDEN, blind_rollout.HORIZONS,
                        blind_rollout.RETRIEVAL_HORIZONS, invariants.N_STEPS, probes.RIDGE_ALPHA, probes.LOGISTIC_C,
                        collapse.R2_MIN, collapse.RANK_MIN]))
    out |= {100 * belief.NOMINAL}  # the belief test's nominal interval, in percent
    out |= {float(g.nx) for g in belief.GRIDS.values()} | {float(g.nv) for g in belief.GRIDS.values()}  # its grids
    out |= set(_leaves(lstm_tuning.N_TRIALS))  # the vector-protocol search's trials per profile
    out |= {float(sum(len(v) for v in lstm_tuning.UWM_SETTINGS_TRIED.values()))}  # the UWM settings it must exceed
    out |= {unumbers.SCI_ABOVE, unumbers.SCI_BELOW}  # where the number rule turns scientific
    out |= rule_thresholds()
    from uwm.testbeds import base as testbeds
    out |= set(_leaves([testbeds.BALANCE, testbeds.LEAKAGE_TIE]))  # protocol §13's choice rule
    from uwm.audit import rules_ours
    from uwm.experiments.testbeds import claims as testbeds_claims
    out |= {rules_ours.ENTROPY_BOUND, testbeds_claims.CONTEXT_MARGIN}  # named thresholds of our rules
    return {abs(v) for v in out}


def rule_thresholds() -> set[float]:
    """Every number a claim's rule compares a statistic with (`x > 0.3`, `p < 0.05`), read from
    the rules' syntax trees, so a protocol that states a rule's threshold is checked against the
    code that applies it."""
    out = set()
    for f in sorted((paths.ROOT / "uwm" / "experiments").glob("*/claims.py")):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Compare):
                for side in (node.left, *node.comparators):
                    side = side.operand if isinstance(side, ast.UnaryOp) else side
                    if isinstance(side, ast.Constant) and type(side.value) in (int, float):
                        out.add(float(side.value))
    return out


def _decimals(token: str) -> int | None:
    if "e" in token.lower():
        return None
    return len(token.split(".")[1]) if "." in token else 0


def _is(value: float, token: str, pool: set[float], rounded: bool) -> bool:
    if any(math.isclose(value, p, rel_tol=1e-9, abs_tol=1e-15) for p in pool):
        return True
    d = _decimals(token)
    return rounded and d is not None and d > 0 and any(math.isclose(round(p, d), value, abs_tol=1e-12) for p in pool)


def typed_numbers(markdown: str, paper: set[float], config: set[float]) -> list[str]:
    """Numbers in `markdown` that are neither configuration constants nor the paper's numbers
    attributed to the paper; one entry per offending number, with its paragraph."""
    text = URL.sub(" ", CODE.sub(" ", markdown))
    bad = []
    for para in re.split(r"\n\s*\n", text):
        owned = bool(OWNER.search(para))
        flat = REFERENCE.sub(" ", para)
        flat = SCI.sub(lambda m: f"{m.group(1)}e{(m.group(2) or m.group(3)).translate(SUPERSCRIPT).replace('−', '-')}", flat)
        for m in NUMBER.finditer(flat):
            token = m.group(1)
            value = abs(float(token))
            if _is(value, token, config, rounded=False):
                continue
            if owned and _is(value, token, paper, rounded=True):
                continue
            bad.append(f"{token!r} in: {' '.join(para.split())[:160]}")
    return bad


def readme_outside_results(text: str) -> str:
    """The README without its generated sections (findings, results, reproduction cost, testbeds)."""
    from uwm.experiments.testbeds import prose as testbeds_prose

    for start, end in (findings.MARKERS, audit.MARKERS, audit.COST_MARKERS, testbeds_prose.README_MARKERS):
        if start in text and end in text:
            text = text[: text.index(start)] + text[text.index(end) + len(end):]
    return text


def markdown_cells(nb_path) -> list[str]:
    nb = json.loads(nb_path.read_text(encoding="utf-8"))
    return ["".join(c["source"]) if isinstance(c["source"], list) else c["source"]
            for c in nb["cells"] if c["cell_type"] == "markdown"]


@pytest.fixture(scope="module")
def pools():
    return paper_numbers(), config_constants()


# ------------------------------------------------------------------ the checker itself

@pytest.mark.parametrize("text", [
    "UWM-JEPA reaches 0.812 on the indicator.",                       # our result, typed
    "We reproduce the tie: 0.901 against 0.894.",                      # the paper's numbers, unattributed
    "The paper reports 0.777 for UWM-JEPA-CF.",                        # attributed, but not the paper's number
    "The drift stays below 3.1 × 10⁻⁷.",                               # scientific notation, typed
    "Training took 1234 s.",
])
def test_checker_flags_typed_numbers(text, pools):
    assert typed_numbers(text, *pools)


@pytest.mark.parametrize("text", [
    "The paper reports 0.770 ± 0.011 with correct actions (Table 2) and p = 0.70.",
    "The paper's context probe gives 0.90 for UWM (rounded as quoted).",
    "Its bound is 2.4 × 10⁻⁷ in the paper (§3, Fig. S1).",
    "5000 steps, batch 8, lr 3e-4, weight decay 1e-5, τ = 0.99; seeds 42, 123, 456, 789, 2024.",
    "Horizons k = 1, 3, 5, 10, 20; hidden 12 / 63 / 255; see Table S2, §4.5 and notebook 05.",
    "Run `python -m uwm run collapse --jobs 7 --seeds 31337` first.",
    "```bash\nmake data  # 2.5 hours\n```",
])
def test_checker_allows_configuration_and_the_papers_numbers(text, pools):
    assert typed_numbers(text, *pools) == []


@pytest.mark.parametrize("markers", [findings.MARKERS, audit.MARKERS, audit.COST_MARKERS])
def test_generated_sections_are_skipped(markers):
    start, end = markers
    text = f"before 1\n{start}\nUWM reaches 0.812.\n{end}\nafter 2\n"
    assert "0.812" not in readme_outside_results(text)
    assert "before 1" in readme_outside_results(text) and "after 2" in readme_outside_results(text)


def test_readme_cost_section_is_what_the_data_files_give():
    """Skipping the cost section is safe only if it is exactly the generator's output."""
    text = paths.README.read_text(encoding="utf-8")
    start, end = audit.COST_MARKERS
    inside = text[text.index(start) + len(start): text.index(end)]
    assert inside == "\n" + audit.cost_markdown(paths.DATA)


def test_readme_testbeds_section_is_what_the_data_give():
    """Skipping the testbeds' lines is safe only if they are exactly the generator's output, from
    the committed data file and the audit's verdicts of the claims they name."""
    from uwm import experiments
    from uwm.experiments.testbeds import prose as testbeds_prose

    text = paths.README.read_text(encoding="utf-8")
    start, end = testbeds_prose.README_MARKERS
    inside = text[text.index(start) + len(start): text.index(end)]
    claims = audit.claims(paths.DATA, ids=testbeds_prose.TRANSFER_CLAIMS)
    assert inside == "\n" + testbeds_prose.readme_block(experiments.load("testbeds", paths.DATA), claims)


def test_readme_findings_section_is_what_the_claims_give():
    """Skipping the findings section is safe only if it is exactly the generator's output, from
    the committed claims and the regime data file (absent: the block says so)."""
    from uwm import experiments
    text = paths.README.read_text(encoding="utf-8")
    start, end = findings.MARKERS
    inside = text[text.index(start) + len(start): text.index(end)]
    claims = json.loads((paths.FIGURES / "claims.json").read_text(encoding="utf-8"))
    regime = experiments.load("regime", paths.DATA) if (paths.DATA / "regime.json").exists() else None
    assert inside == "\n" + findings.findings_markdown(claims, regime)


# ------------------------------------------------------------------ the repository's prose

def test_readme_states_no_typed_numbers(pools):
    bad = typed_numbers(readme_outside_results(paths.README.read_text(encoding="utf-8")), *pools)
    assert not bad, "numbers typed by hand in README.md (generate them, or quote the paper's):\n  " + "\n  ".join(bad)


NOTEBOOKS = sorted(paths.NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))


@pytest.mark.parametrize("path", [pytest.param(p, id=p.stem) for p in NOTEBOOKS]
                         or [pytest.param(None, marks=pytest.mark.skip(reason="no notebooks yet"))])
def test_notebook_markdown_states_no_typed_numbers(path, pools):
    bad = [b for cell in markdown_cells(path) for b in typed_numbers(cell, *pools)]
    assert not bad, f"numbers typed by hand in {path.name}'s markdown cells:\n  " + "\n  ".join(bad)


DOCS = sorted([*(paths.ROOT / "docs").glob("*.md"), paths.ROOT / "CONTRIBUTING.md"])


def test_the_docs_are_checked():
    """The protocol and the contributor's guide are among the files checked."""
    names = {p.relative_to(paths.ROOT).as_posix() for p in DOCS}
    assert {"docs/protocol.md", "CONTRIBUTING.md"} <= names and all(p.exists() for p in DOCS)


@pytest.mark.parametrize("path", [pytest.param(p, id=p.relative_to(paths.ROOT).as_posix()) for p in DOCS])
def test_docs_state_no_typed_numbers(path, pools):
    bad = typed_numbers(path.read_text(encoding="utf-8"), *pools)
    assert not bad, f"numbers typed by hand in {path.relative_to(paths.ROOT).as_posix()}:\n  " + "\n  ".join(bad)
