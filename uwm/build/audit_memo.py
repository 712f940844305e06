"""`python -m uwm.build.audit_memo DATA_DIR OUT`: the audit evaluated once for the notebooks
(`uwm.audit.memo`; the Makefile runs it before every notebook that shows the audit)."""
from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

log = logging.getLogger("uwm.build.audit_memo")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uwm.build.audit_memo", description=__doc__.splitlines()[0])
    ap.add_argument("data_dir", type=Path)
    ap.add_argument("out", type=Path)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    from ..audit import evaluation, memo

    t0 = time.perf_counter()
    try:
        memo.write(args.out, args.data_dir, evaluation.compute)
    except Exception as e:
        # not this step's error to report: without a memo each notebook computes its own
        # claims and, if it must, fails in its own cell with its own sentence
        args.out.unlink(missing_ok=True)
        log.warning("the audit for the notebooks stopped (%s: %s); each notebook computes its own claims.",
                    type(e).__name__, (str(e).strip().splitlines() or [""])[0])
        return 0
    log.warning("audit (read by the notebooks) ran in %.0f s", time.perf_counter() - t0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
