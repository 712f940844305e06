"""`python -m uwm.build.reading EXECUTED OUT`: an executed notebook made fit to commit for reading.

The sources in `notebooks/` are committed stripped (they are what one edits); a reader browsing
the repository sees no figure and no number there. `make figures` therefore also writes a copy
of every executed notebook to `notebooks/executed/`, with outputs, minus what changes from run
to run (papermill's times and paths, nbclient's timestamps), so that the copies are
byte-identical across runs and `git status` stays clean after `make figures`.
"""
from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import nbformat

from ..provenance import atomic_write_text

# Run-dependent keys: papermill's notebook block keeps only the parameters the notebook ran with.
_CELL_KEYS = ("execution", "papermill")


def strip_volatile(nb):
    """The notebook with every run-dependent field removed (in place; also returned)."""
    pm = nb.metadata.get("papermill")
    if pm is not None:
        nb.metadata["papermill"] = {"parameters": dict(pm.get("parameters") or {})}
    nb.metadata.pop("widgets", None)
    for cell in nb.cells:
        for key in _CELL_KEYS:
            cell.metadata.pop(key, None)
        if "injected-parameters" in cell.metadata.get("tags", []):
            cell["id"] = "injected-parameters"  # papermill gives it a random id on every run
    return nb


def write_reading_copy(src, dst) -> Path:
    nb = nbformat.read(str(src), as_version=4)
    return atomic_write_text(Path(dst), nbformat.writes(strip_volatile(nb)) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("executed")
    ap.add_argument("out")
    args = ap.parse_args(argv)
    try:
        write_reading_copy(args.executed, args.out)
    except (OSError, ValueError) as e:
        logging.basicConfig(format="%(message)s")
        logging.getLogger("uwm.build.reading").error("error: cannot make a reading copy of %s: %s", args.executed, e)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
