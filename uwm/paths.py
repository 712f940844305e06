"""Repository folders, derived from this file's location (no absolute paths, no chdir)."""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "data"
FIGURES = ROOT / "figures"
NOTEBOOKS = ROOT / "notebooks"
BUILD = ROOT / "build"
# uwm.build.staging points this at a staged copy, so that a failed notebook leaves the README as it was.
README = Path(os.environ["UWM_README"]) if os.environ.get("UWM_README") else ROOT / "README.md"


def resolve(p: str | os.PathLike, base: Path = NOTEBOOKS) -> Path:
    """Turn a notebook-relative path such as "../data" into a Path.

    Relative paths are taken from `base` (the notebooks folder, the notebooks' working
    directory), so the answer does not depend on where Python was started. Absolute paths
    (the tests pass tmp dirs) are returned unchanged.
    """
    p = Path(p)
    if p.is_absolute():
        return p
    # normpath, not resolve(): folds "notebooks/../data" without following symlinks.
    return Path(os.path.normpath(base / p))
