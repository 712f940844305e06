"""The audit computed once for every notebook of a build (written by `python -m uwm.build.audit_memo`).

Most notebooks show the audit (a section each; 07, 10 and 12 every claim or many), and each
kernel evaluated it afresh: about ten seconds of bootstrap intervals per full audit. The
Makefile runs `uwm.build.audit_memo` once before the notebooks, and the kernels, told the
file by `$UWM_AUDIT_MEMO` (set by the Makefile only), read their claims from it
(`evaluation.claims`).

The file holds the full `claims(DATA_DIR)` and a key: a hash of every input the result could
depend on (the package's source, every file under DATA_DIR and the reference folder, the
folders' paths, the expected profile, the hash seed, the Python, NumPy and SciPy versions). A
reader whose key differs (a data file or the code edited since, another folder, another
profile) ignores the file and computes as before, so the memo can make a build faster, never
different. Nothing else reads or writes it: tests and the command line compute every time.
"""
from __future__ import annotations

import hashlib
import os
import pickle
import sys
from pathlib import Path

from .. import datafile, paths, provenance

ENV = "UWM_AUDIT_MEMO"
_PACKAGE = Path(__file__).resolve().parents[1]


def _files(root: Path, suffix: str | None = None) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts
                  and (suffix is None or p.suffix == suffix))


def key(data_dir, reference_dir=None) -> str:
    """The hash of everything `claims(data_dir, reference_dir=reference_dir)` reads."""
    import numpy
    import scipy

    h = hashlib.blake2b(digest_size=20)

    def add(*parts):
        for part in parts:
            b = part if isinstance(part, bytes) else repr(part).encode()
            h.update(len(b).to_bytes(8, "little") + b)

    add(sys.version, numpy.__version__, scipy.__version__, os.environ.get("PYTHONHASHSEED"),
        os.environ.get("UWM_PROFILE"), os.environ.get("PROFILE"), datafile.expected_profile(data_dir))
    for root, suffix in ((_PACKAGE, ".py"), (Path(data_dir), None), (Path(reference_dir or paths.DATA), None)):
        root = Path(os.path.abspath(root))
        add(str(root))
        for f in _files(root, suffix) if root.is_dir() else ():
            add(f.relative_to(root).as_posix(), f.read_bytes())
    return h.hexdigest()


def read(memo, data_dir, reference_dir=None) -> list[dict] | None:
    """The full audit from the memo file, fresh objects; None when absent, unreadable or stale."""
    try:
        blob = Path(memo).read_bytes()
        stored, claims = pickle.loads(blob)
    except Exception:  # absent, half-written by a killed run, another format: compute instead
        return None
    return claims if stored == key(data_dir, reference_dir) else None


def write(memo, data_dir, compute) -> Path:
    """`compute(data_dir)` (the full audit, `evaluation.compute`) written to the memo file
    (atomically) under the key of the inputs it read."""
    k = key(data_dir)
    claims = compute(data_dir)
    if key(data_dir) != k:  # an input changed while the audit ran: the result may mix both
        raise RuntimeError("an input of the audit changed while it ran")
    return provenance.atomic_write_bytes(memo, pickle.dumps((k, claims), protocol=pickle.HIGHEST_PROTOCOL))
