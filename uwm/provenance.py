"""Determinism, provenance records and atomic file writes.

Stdlib only at import time; torch and numpy are imported inside the functions that need them,
so `uwm.datafile` and the Makefile's `check-data` stay fast.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import platform
import random
import subprocess
import tempfile
from importlib import metadata
from pathlib import Path
from typing import Any

from . import paths

# Versions recorded in every data file (distribution names, as importlib.metadata knows them).
TRACKED_PACKAGES = ("torch", "numpy", "scipy", "scikit-learn", "matplotlib", "papermill")


# --------------------------------------------------------------------------- determinism

def rng(seed: int):
    """A fresh `numpy.random.Generator` for `seed` (pass it around; avoid the global state)."""
    import numpy as np

    return np.random.default_rng(seed)


def set_determinism(seed: int, threads: int = 1):
    """Seed python, numpy and torch, force deterministic torch kernels, fix the thread count.

    The thread count is part of the result: 1 vs 2 threads gives different bits on CPU
    (pytorch/pytorch#88718), so make, CI and pytest all use the same value.
    Returns a `numpy.random.Generator` seeded with `seed`.
    """
    import numpy as np
    import torch

    random.seed(seed)
    np.random.seed(seed % 2**32)  # legacy global state, for libraries that still read it
    torch.manual_seed(seed)
    # The flag alone: `torch.use_deterministic_algorithms` also sets a flag of torch.compile's
    # compiler (which this package never uses) and imports the compiler to do it, 1.4 s in every
    # process that trains (each notebook kernel, each worker of a pool).
    torch._C._set_deterministic_algorithms(True, warn_only=False)
    torch.set_num_threads(threads)
    return rng(seed)


# --------------------------------------------------------------------------- provenance

def _git(*args: str) -> str:
    # --no-optional-locks: `git status` must not rewrite the index behind the user's back.
    out = subprocess.run(
        ["git", "--no-optional-locks", *args],
        cwd=paths.ROOT, capture_output=True, text=True, timeout=10, check=True,
    )
    return out.stdout.strip()


OUTPUTS = ("data", "figures", "README.md")
"""Paths the pipeline writes; their changes do not make the code dirty (see `git_commit`)."""


def git_commit() -> str:
    """Short commit hash, with "-dirty" if tracked files other than the pipeline's own outputs
    (`data/`, `figures/`, the README's generated sections) changed; "unknown" outside git.
    Regenerating the data always modifies those, so they would mark every fresh file dirty."""
    try:
        commit = _git("rev-parse", "--short", "HEAD")
        if not commit:
            return "unknown"
        dirty = _git("status", "--porcelain", "--untracked-files=no", "--", ".",
                     *(f":(exclude){p}" for p in OUTPUTS))
        return commit + ("-dirty" if dirty else "")
    except Exception:  # no git, not a repo, no commit yet, timeout: provenance must not fail
        return "unknown"


@functools.lru_cache(maxsize=None)
def _version(dist: str) -> str | None:
    # once per process: each lookup parses the package's metadata anew (20 ms a provenance
    # block, and every trained run writes one), and the modules this process imported do not
    # change under it
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def versions() -> dict:
    """Python, platform and the versions of the packages that shape the numbers."""
    out = {"python": platform.python_version(), "platform": platform.platform()}
    out.update({name: _version(name) for name in TRACKED_PACKAGES})
    return out


def _torch_threads() -> int | None:
    try:
        import torch
    except ImportError:
        return None
    return torch.get_num_threads()


def provenance(config: dict, seeds: list, profile: str, wall_time_s: float, command: str) -> dict:
    """The `provenance` block of a data file."""
    return {
        "config": config,
        "seeds": list(seeds),
        "profile": profile,
        "package_version": _version("uwm") or "unknown",
        "git_commit": git_commit(),
        "versions": versions(),
        "torch_threads": _torch_threads(),
        "wall_time_s": float(wall_time_s),
        "command": command,
    }


# --------------------------------------------------------------------------- atomic writes

def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# Read once at import: os.umask can only be queried by setting it.
_UMASK = _current_umask()


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write `data` to `path` via a temp file in the same folder and `os.replace`.

    Readers see the old file or the new one, never half of one; on any error the old file is
    left as it was and the temp file is removed. Creates the parent folder if needed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        mode = path.stat().st_mode & 0o777
    except FileNotFoundError:
        mode = 0o666 & ~_UMASK  # what open() would give; mkstemp's 0600 would stick otherwise
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    with contextlib.suppress(OSError):  # make the rename itself durable (not on every OS)
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    return path


STALE_TMP_AGE_S = 300
"""A temp file of `atomic_write_bytes` older than this was left by a killed write (a live one
exists for milliseconds), so `remove_stale_tmp` may delete it."""


def remove_stale_tmp(folder: str | os.PathLike, depth: int = 0, min_age_s: float = STALE_TMP_AGE_S) -> list[Path]:
    """Delete the hidden `.NAME.*.tmp` files that killed atomic writes left in `folder` (and
    `depth` levels of subfolders); returns what was removed. Younger files may belong to a
    write in progress in another process and are kept."""
    import time

    folder = Path(folder)
    pattern = "/".join(["*"] * depth + [".*.tmp"])
    removed = []
    now = time.time()
    for p in folder.glob(pattern):
        with contextlib.suppress(OSError):
            if p.is_file() and not p.is_symlink() and now - p.stat().st_mtime > min_age_s:
                p.unlink()
                removed.append(p)
    return removed


def atomic_write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> Path:
    """Atomic text write (no newline translation: the bytes are exactly `text`)."""
    return atomic_write_bytes(path, text.encode(encoding))


def _json_default(obj: Any):
    # numpy scalars and arrays, torch tensors: all have .tolist() (scalars give a python number).
    tolist = getattr(obj, "tolist", None)
    if callable(tolist):
        return tolist()
    raise TypeError(f"Object of type {type(obj).__name__} is not JSON serializable")


def to_json(obj: Any) -> str:
    """The JSON text written by `atomic_write_json` (NaN/inf raise ValueError)."""
    return json.dumps(obj, indent=1, sort_keys=False, allow_nan=False, default=_json_default) + "\n"


def atomic_write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Serialise `obj` (fails loudly on NaN/inf) and write it atomically."""
    # Serialise first: a failure then never touches the disk.
    return atomic_write_text(path, to_json(obj))
