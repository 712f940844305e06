"""All-or-nothing notebook runs: a notebook's figures, tables and README edits land together or not at all.

`python -m uwm.build.staging NOTEBOOK EXECUTED --figures DIR [--readme README.md] [-p NAME VALUE ...]`
runs NOTEBOOK with papermill, with `FIGURES_DIR` pointing at a fresh staging folder and the
README redirected to a staged copy (`UWM_README`, read by `uwm.paths`). Only when every cell has
run are the staged files moved into DIR (each with `os.replace`; unchanged files are left alone),
the README replaced and EXECUTED written. A failed notebook leaves DIR, the README and EXECUTED
as they were, removes its staging folder and temporary notebook, and prints one sentence naming
the notebook, the cell and its error (exit status 1; 2 for bad arguments).

The executed copy reads as if the notebook had written to DIR and the README directly: once the
run has succeeded, and before EXECUTED is written, every staged path in it (the injected
`FIGURES_DIR`, papermill's record of the parameters, and the paths the cells printed, such as
notebook 10's "Wrote `…/claims.md`") is replaced by the path the file was published to
(`unstage`). The staging folder is a detail of how the run was made safe, not of its result.
"""
from __future__ import annotations

import argparse
import logging
import os
import shutil
import sys
from pathlib import Path

log = logging.getLogger("uwm.build.staging")


def _value(text: str):
    """A `-p NAME VALUE` value as papermill's CLI reads it: True/False/None, int, float, else str."""
    if text in ("True", "False", "None"):
        return {"True": True, "False": False, "None": None}[text]
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _first_line(text: str, limit: int = 300) -> str:
    line = next((ln.strip() for ln in str(text).splitlines() if ln.strip()), "")
    return line if len(line) <= limit else line[: limit - 1] + "…"


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    elif path.exists() or path.is_symlink():
        path.unlink()


def stage_dir(executed: Path) -> Path:
    """Where the run of `executed` stages its outputs (next to it, hidden, per notebook)."""
    return executed.parent / f".stage-{executed.stem}"


def publish(staged: Path, dest: Path) -> list[Path]:
    """Move every file of `staged` into `dest` (unchanged files are not touched); the moved ones."""
    moved = []
    dest.mkdir(parents=True, exist_ok=True)
    for src in sorted(p for p in staged.rglob("*") if p.is_file()):
        target = dest / src.relative_to(staged)
        if target.is_file() and target.read_bytes() == src.read_bytes():
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(src, target)
        moved.append(target)
    return moved


def _forms(path: Path, cwd: Path) -> list[str]:
    """The ways a notebook may print `path`: relative to its working directory (its parameters),
    relative to the repository (`datafile.display_path`), absolute (as given and resolved)."""
    from ..datafile import display_path

    out = [os.path.relpath(path.resolve(), cwd), display_path(path), os.path.abspath(path), str(path.resolve())]
    return [Path(x).as_posix() for x in out]


def published_paths(pairs, cwd: Path) -> dict[str, str]:
    """{staged path as the notebook may print it: the same form of the published path}, for
    each (staged, published) pair; longest first, so that "../build/…/figures" is replaced
    before its tail "build/…/figures"."""
    out: dict[str, str] = {}
    for staged, final in pairs:
        for a, b in zip(_forms(Path(staged), cwd), _forms(Path(final), cwd)):
            if a != b:
                out.setdefault(a, b)
    return dict(sorted(out.items(), key=lambda kv: -len(kv[0])))


def _swap(text, mapping: dict[str, str]):
    if isinstance(text, list):
        return [_swap(t, mapping) for t in text]
    if not isinstance(text, str):
        return text
    for a, b in mapping.items():
        text = text.replace(a, b)
    return text


def unstage(nb_path: Path, mapping: dict[str, str]) -> None:
    """Rewrite the executed notebook `nb_path` in place, staged paths replaced by published ones
    (`published_paths`): the injected-parameters cell, papermill's parameters and every text
    output (streams and text/* data; images are left alone). Only a successful run calls this,
    just before it publishes its files, so each path named is where the file ends up; should the
    rewrite fail, nothing has been published yet."""
    import nbformat

    if not mapping:
        return
    nb = nbformat.read(str(nb_path), as_version=nbformat.NO_CONVERT)
    pm = (nb.get("metadata") or {}).get("papermill") or {}
    if isinstance(pm.get("parameters"), dict):
        pm["parameters"] = {k: _swap(v, mapping) for k, v in pm["parameters"].items()}
    for cell in nb.get("cells", []):
        if "injected-parameters" in (cell.get("metadata") or {}).get("tags", []):
            cell["source"] = _swap(cell.get("source", ""), mapping)
        for out in cell.get("outputs", []) or []:
            if "text" in out:
                out["text"] = _swap(out["text"], mapping)
            for mime, value in (out.get("data") or {}).items():
                if mime.startswith("text/"):
                    out["data"][mime] = _swap(value, mapping)
    nbformat.write(nb, str(nb_path))


def run(notebook: Path, executed: Path, figures: Path, readme: Path | None = None,
        parameters: dict | None = None, cwd: Path | None = None, log_output: bool = True) -> int:
    """Execute `notebook` all-or-nothing (see the module docstring); the exit status."""
    import papermill as pm

    from . import papermill_runner

    notebook, executed, figures = Path(notebook), Path(executed), Path(figures)
    stage = stage_dir(executed)
    tmp = executed.with_name(executed.stem + ".tmp.ipynb")
    for stale in (stage, tmp):  # left by a killed run: never published
        _remove(stale)
    staged_figures = stage / "figures"
    staged_figures.mkdir(parents=True)
    # relative to the kernel's working directory: no machine path in the executed copy
    kernel_cwd = Path(cwd or notebook.parent).resolve()
    params = {**(parameters or {}), "FIGURES_DIR": os.path.relpath(staged_figures.resolve(), kernel_cwd)}
    env_before = {k: os.environ.get(k) for k in ("UWM_README", "UWM_PROFILE", "PYTHONHASHSEED")}
    # a fixed hash seed for the kernel: matplotlib's PDF writer orders some objects by hash, so
    # without it a figure's PDF bytes change from one process to the next
    os.environ["PYTHONHASHSEED"] = "0"
    staged_readme = readme_before = None
    if readme is not None:
        staged_readme = stage / "README.md"
        shutil.copy2(readme, staged_readme)
        readme_before = staged_readme.read_bytes()
        os.environ["UWM_README"] = str(staged_readme.resolve())  # the kernel inherits it
    if "PROFILE" in params:
        os.environ["UWM_PROFILE"] = str(params["PROFILE"])  # datafile.load checks each file's profile
    try:
        try:
            wall = papermill_runner.run(notebook, tmp, params, cwd=str(cwd or notebook.parent))  # over IPC
        except pm.PapermillExecutionError as e:
            # exec_count is Jupyter's In [n]; the cell index would count papermill's injected cell
            log.error("%s failed in cell In [%s] `%s` (%s: %s); %s and the README are unchanged.", notebook,
                      e.exec_count, _first_line(e.source, 60), e.ename, _first_line(e.evalue).rstrip("."), figures)
            return 1
        except Exception as e:  # kernel died, notebook unreadable
            log.error("%s did not run (%s: %s); %s and the README are unchanged.", notebook,
                      type(e).__name__, _first_line(e).rstrip("."), figures)
            return 1
        finally:
            for k, v in env_before.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        # the executed copy names the published paths, not the staging folder (module docstring)
        unstage(tmp, published_paths([(staged_figures, figures)]
                                     + ([(staged_readme, Path(readme))] if staged_readme is not None else []),
                                     kernel_cwd))
        publish(staged_figures, figures)
        # only a notebook that rewrote a README block publishes it: compared with the README as it
        # was staged, not as it is now (under make -j2 another notebook may have published since,
        # and this one's unchanged copy would put the old blocks back)
        if staged_readme is not None and staged_readme.read_bytes() != readme_before:
            os.replace(staged_readme, readme)
        os.replace(tmp, executed)
        log.warning("%s ran in %.0f s", notebook.name, wall)  # the one line per notebook in the make log
        return 0
    finally:  # success or failure (or Ctrl-C): no staging folder, no .tmp notebook left behind
        _remove(stage)
        _remove(tmp)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m uwm.build.staging", description=__doc__.splitlines()[0])
    p.add_argument("notebook", type=Path)
    p.add_argument("executed", type=Path, help="where the executed copy goes")
    p.add_argument("--figures", type=Path, required=True, help="folder the staged outputs move into")
    p.add_argument("--readme", type=Path, help="README whose generated blocks the notebook may rewrite")
    p.add_argument("--cwd", type=Path, help="kernel working directory (default: the notebook's folder)")
    p.add_argument("-p", "--parameter", nargs=2, action="append", default=[], metavar=("NAME", "VALUE"))
    p.add_argument("--no-log-output", action="store_true", help="do not echo the cells' output")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    logging.getLogger("papermill").setLevel(logging.WARNING)
    if not args.notebook.is_file():
        log.error("%s is not a notebook file.", args.notebook)
        return 2
    if args.readme is not None and not args.readme.is_file():
        log.error("--readme %s is not a file.", args.readme)
        return 2
    return run(args.notebook, args.executed, args.figures, args.readme,
               {k: _value(v) for k, v in args.parameter}, args.cwd, not args.no_log_output)


if __name__ == "__main__":
    sys.exit(main())
