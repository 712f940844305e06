"""Loading `data/EXP.json` with one-sentence errors that say how to regenerate the file.

Relative `data_dir` values are taken from the current working directory, like any path:
notebooks run in `notebooks/` and pass "../data", the CLI runs at the repo root and passes
"data"; both mean the same folder.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import NoReturn

from . import paths

EXPERIMENTS = (
    "theorem", "invariants", "collapse", "context_probe",
    "blind_rollout", "action_binding", "ablations",
)
# Committed reference numbers read by the audit notebook; not produced by `uwm run`.
REFERENCE_FILES = ("paper_reported",)

REGEN = {name: f"make data-{name}" for name in EXPERIMENTS}

# Keys each experiment's data file must hold, registered next to the experiment code.
# A key is a top-level name, a dotted path ("config.steps") or "rows[].key" (every row).
REQUIRED: dict[str, tuple[str, ...]] = {name: () for name in EXPERIMENTS}


class DataFileError(Exception):
    """A data file is missing or malformed; the message is one sentence with the fix."""

    def __init__(self, message: str, path: Path | None = None, name: str | None = None):
        super().__init__(message)
        self.message = message
        self.path = path
        self.name = name

    def __str__(self) -> str:
        return self.message

    def _render_traceback_(self):
        # IPython/Jupyter show this instead of the traceback: just the sentence.
        return [str(self)]


def display_path(path: Path) -> str:
    """`path` relative to the repo root when it lies inside it, else as given."""
    try:
        return Path(path).resolve().relative_to(paths.ROOT.resolve()).as_posix()
    except (ValueError, OSError):
        return str(path)


def _fix(name: str) -> str:
    if name in REGEN:
        return f"regenerate it with `{REGEN[name]}`"
    return "restore it from the repository (it is committed, not generated)"


def _lookup(obj: dict, key: str) -> bool:
    """True when `key` (top-level, dotted, or "rows[].x") is present."""
    if key.startswith("rows[]."):
        rows = obj.get("rows")
        return isinstance(rows, list) and all(
            isinstance(r, dict) and _lookup(r, key[len("rows[]."):]) for r in rows
        )
    node = obj
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def load(name: str, data_dir: str | os.PathLike, required: tuple[str, ...] = ()) -> dict:
    """Read and check `data_dir/name.json`; raise `DataFileError` with the fix otherwise.

    Experiment files must carry `experiment == name`, a `provenance` block and a non-empty
    list `rows`; reference files (not in `REGEN`) are only checked to be a JSON object.
    `required` adds to the keys registered in `REQUIRED[name]`.
    """
    path = Path(data_dir) / f"{name}.json"
    shown = display_path(path)
    fix = _fix(name)

    def fail(problem: str) -> NoReturn:
        raise DataFileError(f"{shown} {problem}; {fix}.", path=path, name=name)

    if not path.is_file():
        fail("is missing")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        fail("is not UTF-8 text (corrupted)")
    except OSError as e:
        fail(f"cannot be read ({e.strerror or type(e).__name__})")
    if not text.strip():
        fail("is empty")
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as e:
        fail(f"is not valid JSON (truncated or corrupted near line {e.lineno}, column {e.colno})")
    if not isinstance(obj, dict):
        fail(f"holds a JSON {type(obj).__name__}, not an object")

    if name in REGEN:
        if obj.get("experiment") != name:
            found = obj.get("experiment")
            what = "no `experiment` field" if found is None else f"experiment {found!r}"
            fail(f"has {what} instead of {name!r}")
        if not isinstance(obj.get("provenance"), dict):
            fail("has no `provenance` block")
        rows = obj.get("rows")
        if rows is None:
            fail("has no `rows`")
        if not isinstance(rows, list):
            fail(f"has `rows` of type {type(rows).__name__}, not a list")
        if not rows:
            fail("has an empty `rows` list")

    for key in (*REQUIRED.get(name, ()), *required):
        if not _lookup(obj, key):
            fail(f"lacks the required key `{key}`")
    return obj


def check_all(data_dir: str | os.PathLike, names=None) -> list[str]:
    """One sentence per problem among the data files (default: every one); [] when fine."""
    names = (*EXPERIMENTS, *REFERENCE_FILES) if names is None else tuple(names)
    problems = []
    for name in names:
        try:
            load(name, data_dir)
        except DataFileError as e:
            problems.append(str(e))
    return problems


def check_main(data_dir: str | os.PathLike, names=None, stream=None) -> int:
    """CLI helper for `python -m uwm check-data`: print the problems, return the exit code."""
    problems = check_all(data_dir, names)
    stream = sys.stderr if stream is None else stream
    for p in problems:
        print(p, file=stream)
    return 2 if problems else 0


if __name__ == "__main__":  # python -m uwm.datafile [DATA_DIR]
    sys.exit(check_main(sys.argv[1] if len(sys.argv) > 1 else "data"))
