"""The package's import graph, measured from the source: modules, layers, cycles, imports that run
up a layer, and private names used from outside their module.

`python -m uwm.build.imports` prints the measures; `tests/test_layout.py` holds the package to
them. It reads the syntax trees only (nothing of the package is imported), and counts every
import, including the lazy ones inside functions: a lazy import still makes the importer depend
on the imported module, it only hides the cycle from Python's loader.

Layers are declared, not inferred (`LAYERS`): a module may import modules of its own layer or a
lower one, never a higher one. A layer is a set of module-name patterns; the first layer whose
pattern matches a module holds it.
"""
from __future__ import annotations

import argparse
import ast
import fnmatch
import sys
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

LAYERS = (
    ("ground", ("uwm", "uwm.paths", "uwm.profiles", "uwm.kinds", "uwm.numbers", "uwm.stats", "uwm.probes", "uwm.schemas",
                "uwm.provenance", "uwm.datafile", "uwm.style", "uwm.authors", "uwm.pools")),
    ("model", ("uwm.env", "uwm.alphabet", "uwm.density", "uwm.model", "uwm.baselines", "uwm.posterior", "uwm.testbeds*")),
    ("loop", ("uwm.train",)),
    ("ensemble", ("uwm.ensemble",)),
    ("runs", ("uwm.runs",)),
    ("reading", ("uwm.protocols", "uwm.evaluate", "uwm.fingerprints", "uwm.bench")),
    ("presentation", ("uwm.plots", "uwm.prose", "uwm.diagrams", "uwm.audit.rules", "uwm.audit.rules_ours")),
    ("experiments", ("uwm.experiments*",)),
    ("audit", ("uwm.audit*",)),
    ("build", ("uwm.build*",)),
    ("face", ("uwm.cli", "uwm.__main__")),
)
"""From the ground up; a module may import its own layer and the layers below it, never one above.
ground: what every layer uses (seeds and profiles, numbers, statistics and the probes, schemas,
data files, the figure style, the authors' records, the evaluation's worker processes); model: the paper's objects, the baselines and the
testbeds; loop: the training loop; ensemble: many runs trained as one, on the loop's parts; runs: the
run cache and the planner above both; reading: the open choices' vocabulary, probes, evaluation; presentation: what
experiments share to draw and judge; experiments: the registry and one folder each; audit: the
claims over every experiment; build: the notebooks' runner and the report; face: the command
line."""

NAMES = tuple(name for name, _ in LAYERS)


def layer_of(module: str) -> int:
    for i, (_, patterns) in enumerate(LAYERS):
        if any(fnmatch.fnmatchcase(module, p) for p in patterns):
            return i
    raise KeyError(f"module {module} is on no layer of uwm.build.imports.LAYERS; add it to one")


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the package (uwm/**/*.py), by dotted name."""
    return {module_name(p, root): p for p in sorted((root / "uwm").rglob("*.py"))}


def _resolve(importer: str, is_package: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = importer.split(".") if is_package else importer.split(".")[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


@dataclass
class Graph:
    modules: dict[str, Path]
    edges: dict[str, set[str]] = field(default_factory=dict)
    """importer -> the package's modules it imports (anywhere in its body)"""
    private: list[tuple[str, int, str, str]] = field(default_factory=list)
    """(importer, line, defining module, name): a private name of another module used"""

    def cycles(self) -> list[list[str]]:
        """Strongly connected components of more than one module (Tarjan's algorithm)."""
        index, low, stack, on, out = {}, {}, [], set(), []

        def visit(v):
            index[v] = low[v] = len(index)
            stack.append(v)
            on.add(v)
            for w in sorted(self.edges.get(v, ())):
                if w not in index:
                    visit(w)
                    low[v] = min(low[v], low[w])
                elif w in on:
                    low[v] = min(low[v], index[w])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))

        sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))
        for v in sorted(self.modules):
            if v not in index:
                visit(v)
        return sorted(out)

    def upward(self) -> list[tuple[str, str]]:
        """Imports from a module to one of a higher declared layer."""
        return sorted((a, b) for a, bs in self.edges.items() for b in bs if layer_of(b) > layer_of(a))

    def depth(self) -> int:
        """The number of levels of the graph once each cycle is one node (its longest chain)."""
        comp = {m: m for m in self.modules}
        for c in self.cycles():
            for m in c:
                comp[m] = c[0]
        succ: dict[str, set[str]] = {}
        for a, bs in self.edges.items():
            succ.setdefault(comp[a], set()).update(comp[b] for b in bs if comp[b] != comp[a])
        memo: dict[str, int] = {}

        def level(v):
            if v not in memo:
                memo[v] = 1 + max((level(w) for w in succ.get(v, ())), default=0)
            return memo[v]

        return max((level(v) for v in set(comp.values())), default=0)


def _private_defs(tree: ast.Module) -> set[str]:
    out = set()
    for node in tree.body:
        targets = []
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            targets = [node.name]
        elif isinstance(node, ast.Assign):
            targets = [t.id for t in node.targets if isinstance(t, ast.Name)]
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            targets = [node.target.id]
        out |= {t for t in targets if t.startswith("_") and not t.startswith("__")}
    return out


def graph(root: Path = ROOT) -> Graph:
    mods = modules(root)
    trees = {m: ast.parse(p.read_text(encoding="utf-8")) for m, p in mods.items()}
    privates = {m: _private_defs(t) for m, t in trees.items()}
    g = Graph(mods)
    for m, tree in trees.items():
        is_pkg = mods[m].name == "__init__.py"
        targets: set[str] = set()
        aliases: dict[str, str] = {}  # a local name bound to one of the package's modules
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    if a.name in mods:
                        targets.add(a.name)
                        if a.asname:
                            aliases[a.asname] = a.name
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(m, is_pkg, node)
                for a in node.names:
                    sub = f"{base}.{a.name}" if base else a.name
                    if sub in mods:  # `from pkg import module`
                        targets.add(sub)
                        aliases[a.asname or a.name] = sub
                    elif base in mods:
                        targets.add(base)
                        if a.name in privates[base] and base != m:
                            g.private.append((m, node.lineno, base, a.name))
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases):
                owner = aliases[node.value.id]
                if owner != m and node.attr in privates[owner]:
                    g.private.append((m, node.lineno, owner, node.attr))
        g.edges[m] = targets - {m}
    return g


def report(g: Graph) -> str:
    up, cyc = g.upward(), g.cycles()
    lines = [f"modules: {len(g.modules)}",
             f"imports: {sum(len(v) for v in g.edges.values())}",
             f"levels (longest import chain, a cycle counted once): {g.depth()}",
             f"declared layers: {len(LAYERS)} ({', '.join(NAMES)})",
             f"import cycles: {len(cyc)}"]
    lines += [f"  {' <-> '.join(c)}" for c in cyc]
    lines.append(f"imports up a layer: {len(up)}")
    lines += [f"  {a} ({NAMES[layer_of(a)]}) -> {b} ({NAMES[layer_of(b)]})" for a, b in up]
    exp = [p for p in g.private if p[0].startswith("uwm.experiments.")]
    lines.append(f"private names used from outside their module: {len(g.private)} "
                 f"({len(exp)} in uwm/experiments/)")
    by_pair: dict[tuple[str, str], int] = {}
    for importer, _, owner, _ in g.private:
        by_pair[(importer, owner)] = by_pair.get((importer, owner), 0) + 1
    lines += [f"  {a} -> {b}: {n}" for (a, b), n in sorted(by_pair.items(), key=lambda kv: -kv[1])]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uwm.build.imports", description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=ROOT, help="the checkout to measure (default: this one)")
    args = ap.parse_args(argv)
    try:
        print(report(graph(args.root)))
    except KeyError as e:
        print(e.args[0], file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
