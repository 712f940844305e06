"""Loading `data/EXP.json` with one-sentence errors that say how to regenerate the file.

Relative `data_dir` values are taken from the current working directory, like any path:
notebooks run in `notebooks/` and pass "../data", the CLI runs at the repo root and passes
"data"; both mean the same folder.
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
import os
import stat
import sys
from pathlib import Path
from typing import NoReturn

from . import paths, provenance, schemas

EXPERIMENTS = (
    "theorem", "invariants", "collapse", "context_probe",
    "blind_rollout", "action_binding", "ablations",
    "lstm_tuning", "protocol_validation", "multiverse",
)
# Committed reference numbers read by the audit notebook; not produced by `uwm run`.
REFERENCE_FILES = ("paper_reported",)
# Files whose per-seed rows sit one level down (the multiverse: each universe's experiments).
NESTED_ROWS = ("multiverse",)
# The cost section's inputs: checked when present, never required.
OPTIONAL_FILES = ("runs", "bench")

# Our own experiments beyond the paper (notebooks 08, 09, 11): regenerated like the others,
# checked by `check_all` when present.
OURS = ("predictors", "belief", "regime", "testbeds")

REGEN = {name: f"make data-{name}" for name in (*EXPERIMENTS, *OURS)}

# A data file larger than this is refused before it is read (a runaway writer, a wrong file).
MAX_BYTES = 100 * 2**20


class DataFileError(Exception):
    """A data file is missing or malformed; the message is one sentence with the fix."""

    def __init__(self, message: str, path: Path | None = None, name: str | None = None,
                 absent: bool = False):
        super().__init__(message)
        self.message = message
        self.path = path
        self.name = name
        self.absent = absent
        """True only when the file does not exist (nothing at its path, not even a dangling
        symlink): the one case the audit reports as `no data`. A file that exists and is refused
        for anything else is an error."""

    def __str__(self) -> str:
        return self.message

    def _render_traceback_(self):
        # IPython/Jupyter show this instead of the traceback: just the sentence.
        return [str(self)]


def display_path(path: Path) -> str:
    """`path` relative to the repo root when it lies inside it, else as given."""
    # The file's own name is never resolved: a symlink (or a symlink loop) is shown as itself.
    p = Path(os.path.abspath(path))
    for root in (paths.ROOT, paths.ROOT.resolve()):
        try:
            return p.relative_to(os.path.abspath(root)).as_posix()
        except ValueError:
            pass
    try:
        return (p.parent.resolve() / p.name).relative_to(paths.ROOT.resolve()).as_posix()
    except (ValueError, OSError, RuntimeError):
        return str(path)


def fix(name: str) -> str:
    """How to repair data file `name`: the command that regenerates it, or where it comes from."""
    return _fix(name)


def _fix(name: str) -> str:
    if name in OPTIONAL_FILES:
        return f"regenerate it with `make {'bench' if name == 'bench' else 'data'}`"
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


class _Duplicate(ValueError):
    pass


class _NonFinite:
    """Stands in for NaN, Infinity or an overflowing number while parsing, so the file's
    first such value can be reported by its JSON path."""

    def __init__(self, text: str):
        self.text = text


def _no_duplicates(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise _Duplicate(k)
        out[k] = v
    return out


def _find_nonfinite(x, path=()):
    if isinstance(x, _NonFinite):
        return path, x.text
    items = x.items() if isinstance(x, dict) else enumerate(x) if isinstance(x, list) else ()
    for k, v in items:
        hit = _find_nonfinite(v, (*path, k))
        if hit:
            return hit
    return None


def parse(text: str):
    """`json.loads` that refuses NaN, ±Infinity, numbers that overflow to infinity and repeated
    keys (ValueError with a clause naming the JSON path); JSONDecodeError as usual."""
    seen = []  # the parser's hooks note a non-finite number; only then is the object walked

    def constant(t: str) -> _NonFinite:
        seen.append(t)
        return _NonFinite(t)

    def number(t: str):
        x = float(t)
        if math.isfinite(x):
            return x
        seen.append(t)  # 1e999: overflows to infinity
        return _NonFinite(t)

    try:
        obj = json.loads(text, parse_constant=constant, parse_float=number, object_pairs_hook=_no_duplicates)
    except _Duplicate as e:
        raise ValueError(f"repeats the key `{e.args[0]}` in one object") from None
    hit = _find_nonfinite(obj) if seen else None  # the walk was a third of a load's time
    if hit:
        raise ValueError(f"has the non-finite number {hit[1]} at `{schemas.json_path(hit[0])}`")
    return obj


def expected_profile(data_dir) -> str | None:
    """The profile every file of `data_dir` must have: $UWM_PROFILE or $PROFILE when set, else
    "paper" for the committed `data/` folder (a smoke file copied there is refused), else any."""
    env = os.environ.get("UWM_PROFILE") or os.environ.get("PROFILE")
    if env:
        return env
    try:
        return "paper" if Path(data_dir).resolve() == paths.DATA.resolve() else None
    except OSError:
        return None


def _file_problem(path: Path) -> str | None:
    """Why `path` cannot be read as a data file (missing, a directory, a loop, too big), or None."""
    try:
        st = path.stat()
    except OSError as e:
        if e.errno == errno.ELOOP:
            return "is a symlink loop"
        if path.is_symlink():
            return "is a symlink to a missing file"
        if isinstance(e, FileNotFoundError):
            return "is missing"
        return f"cannot be read ({e.strerror or type(e).__name__})"
    if stat.S_ISDIR(st.st_mode):
        return "is a directory, not a file"
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file"
    if st.st_size > MAX_BYTES:
        return f"is {st.st_size / 2**20:.0f} MB, more than the {MAX_BYTES / 2**20:.0f} MB a data file may hold"
    return None


def load(name: str, data_dir: str | os.PathLike, required: tuple[str, ...] = (),
         profile: str | None = None) -> dict:
    """Read and validate `data_dir/name.json`; raise `DataFileError` with the fix otherwise.

    Every number must be finite and no key repeated. Experiment files must carry
    `experiment == name`, a `provenance` block and a non-empty list `rows`, conform to
    `schemas.SCHEMAS[name]` (types and the range each quantity's definition allows), have
    consistent seeds (`schemas.consistency_problem`), values within the bounds that depend on
    the file's own records and fields that agree with each other (`schemas.bounds_problem`), and
    the profile the folder is used as (`profile`, default `expected_profile(data_dir)`).
    Reference files are checked against their schema when they have one. `required` adds keys
    ("config.steps", "rows[].x") the caller needs beyond the schema.
    """
    path = Path(data_dir) / f"{name}.json"
    shown = display_path(path)
    fix = _fix(name)

    def fail(problem: str, absent: bool = False) -> NoReturn:
        raise DataFileError(f"{shown} {problem}; {fix}.", path=path, name=name, absent=absent)

    problem = _file_problem(path)
    if problem:
        fail(problem, absent=problem == "is missing")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        fail("is not UTF-8 text (corrupted)")
    except OSError as e:
        fail(f"cannot be read ({e.strerror or type(e).__name__})")
    if not text.strip():
        fail("is empty")
    try:
        obj = parse(text)
    except json.JSONDecodeError as e:
        fail(f"is not valid JSON (truncated or corrupted near line {e.lineno}, column {e.colno})")
    except ValueError as e:
        fail(str(e))
    except RecursionError:
        fail("is nested too deeply to be a data file")
    if not isinstance(obj, dict):
        fail(f"holds a JSON {type(obj).__name__}, not an object")

    if name in REGEN:
        if obj.get("experiment") != name:
            found = obj.get("experiment")
            what = "no `experiment` field" if found is None else f"experiment {found!r}"
            fail(f"has {what} instead of {name!r}")
        if not isinstance(obj.get("provenance"), dict):
            fail("has no `provenance` block")
        rows = obj.get("rows", [None] if name in NESTED_ROWS else None)
        if rows is None:
            fail("has no `rows`")
        if not isinstance(rows, list):
            fail(f"has `rows` of type {type(rows).__name__}, not a list")
        if not rows:
            fail("has an empty `rows` list")
    for key in required:
        if not _lookup(obj, key):
            fail(f"lacks the required key `{key}`")
    expected = expected_profile(data_dir) if profile is None else profile
    key = (name, hashlib.blake2b(text.encode("utf-8"), digest_size=16).digest(), expected)
    if key not in _VERDICTS:  # the same text of the same file is judged once per process
        _VERDICTS[key] = _stored(key, lambda: (
            schemas.schema_problem(name, obj) or schemas.consistency_problem(name, obj)
            or schemas.bounds_problem(name, obj) or schemas.profile_problem(obj, expected)))
    if _VERDICTS[key]:
        fail(_VERDICTS[key])
    return obj


_VERDICTS: dict = {}
"""`load`'s schema, consistency, bounds and profile verdicts by (file name, the text's hash,
the expected profile): the verdict is a function of these alone, and `check-data` after one
broken file judged the fifteen unbroken ones again (a second of jsonschema each time). The
text is still read and parsed at every load: an edited file is another key."""

VERDICTS_ENV = "UWM_VERDICTS"
"""A folder where `load`'s verdicts are kept across processes, set by the Makefile's figures rule
only: `check-data` judges every file once and the notebooks' kernels, which load the same texts,
read its verdicts. The key adds the code that judges (uwm/schemas.py), jsonschema's and Python's
versions; a folder that is not set judges in-process only, as before."""


def _stored(key: tuple, judge) -> str | None:
    folder = os.environ.get(VERDICTS_ENV)
    if not folder:
        return judge()
    from importlib.metadata import version

    h = hashlib.blake2b(repr(key).encode("utf-8"), digest_size=20)
    h.update(Path(schemas.__file__).read_bytes() + f"{version('jsonschema')} {sys.version}".encode())
    path = Path(folder) / f"{h.hexdigest()}.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))["verdict"]
    except (OSError, ValueError, KeyError, TypeError):  # not judged yet (or a torn file): judge it
        pass
    verdict = judge()
    provenance.atomic_write_text(path, json.dumps({"verdict": verdict}))
    return verdict


def check_all(data_dir: str | os.PathLike, names=None) -> list[str]:
    """One sentence per problem among the data files (default: every one); [] when fine."""
    if names is None:
        names = (*EXPERIMENTS, *REFERENCE_FILES,
                 *(n for n in (*OURS, *OPTIONAL_FILES) if os.path.lexists(Path(data_dir) / f"{n}.json")))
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
