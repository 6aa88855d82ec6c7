"""The layout guards itself: imports run one way between packages and between replay's wings.

Every module's imports are read with ``ast`` (module-level, function-level and
``TYPE_CHECKING`` imports alike: a type-only import is still an arrow a reader follows).
Three rules, each failure printing the offending file and line:

1. The four packages: ``ingest`` and ``sensors`` at the bottom (each imports only itself),
   ``reconstruct`` above them, ``replay`` on top.
2. Inside ``replay``, each wing imports only the wings its row of ``WINGS`` names; the
   modules directly under ``replay/`` (the command, the demo, the progress bar) sit on top.
3. No import cycle anywhere, between modules of one package or across packages.

``docs/architecture.md`` carries the same table; a test keeps the two equal.
"""

from __future__ import annotations

import ast
import itertools
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ('ingest', 'sensors', 'reconstruct', 'replay')
PACKAGE_MAY_IMPORT = {
    'ingest': {'ingest'},
    'sensors': {'sensors'},
    'reconstruct': {'ingest', 'sensors', 'reconstruct'},
    'replay': set(PACKAGES),
}
# wing → the wings it may import (besides itself); the bottom packages are open to all
WINGS = {
    'shared': set(),
    'ccsds': set(),
    'prediction': {'ccsds'},
    'guidance': {'shared'},
    'simulation': {'shared', 'ccsds', 'prediction', 'guidance'},
    'analysis': {'shared', 'ccsds', 'prediction', 'guidance'},
    'outputs': {'shared', 'ccsds', 'prediction', 'guidance', 'analysis'},
    'console': {'shared', 'ccsds', 'outputs'},
    'archive': {'shared', 'analysis', 'outputs'},
}
TOP_MODULES = {'__init__', 'cli', 'cli_arguments', 'compile_ahead', 'demo', 'step_progress'}


@dataclass(frozen=True)
class Import:
    """One import statement's target, resolved to a dotted module name."""

    source: str  # the importing module, dotted
    target: str  # the imported module (or package), dotted
    path: Path
    line: int

    def where(self) -> str:
        text = self.path.read_text().splitlines()[self.line - 1].strip()
        return f'{self.path.relative_to(ROOT)}:{self.line}: {text}'


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix('').parts)
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)


def project_modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob('*.py'))}


def _resolve(node: ast.ImportFrom, source: str, is_package: bool) -> str:
    if not node.level:
        return node.module or ''
    base = source.split('.')
    base = base if is_package else base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return '.'.join([*base, node.module] if node.module else base)


def imports_of(source: str, path: Path, modules: dict[str, Path]) -> Iterator[Import]:
    """The project modules ``source`` imports (``from pkg import mod`` counts as ``pkg.mod``)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split('.')[0] in PACKAGES:
                    yield Import(source, alias.name, path, node.lineno)
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(node, source, path.name == '__init__.py')
            if target.split('.')[0] not in PACKAGES:
                continue
            for alias in node.names:
                sub = f'{target}.{alias.name}'
                yield Import(source, sub if sub in modules else target, path, node.lineno)


def all_imports() -> list[Import]:
    modules = project_modules()
    return [i for m, p in modules.items() for i in imports_of(m, p, modules)]


def wing_of(module: str) -> str | None:
    """The wing of a ``replay`` module (``None`` for the modules on top)."""
    parts = module.split('.')
    if parts[0] != 'replay' or len(parts) < 2 or parts[1] in TOP_MODULES:
        return None
    return parts[1] if len(parts) > 2 or parts[1] in WINGS else None


def test_packages_import_one_way():
    bad = [
        i.where()
        for i in all_imports()
        if i.target.split('.')[0] not in PACKAGE_MAY_IMPORT[i.source.split('.')[0]]
    ]
    assert not bad, 'imports against the four-package rule:\n' + '\n'.join(bad)


def test_wings_import_as_their_table_says():
    bad = []
    for i in all_imports():
        src, dst = wing_of(i.source), wing_of(i.target)
        if i.source.startswith('replay') and i.target.startswith('replay'):
            if src is None and i.source.split('.')[1] not in TOP_MODULES:
                bad.append(f'{i.where()}  (module outside every wing)')
            elif src is not None and dst is None and i.target != 'replay':
                bad.append(f'{i.where()}  (a wing imports the top: {i.target})')
            elif src is not None and dst not in (None, src) and dst not in WINGS[src]:
                bad.append(f'{i.where()}  ({src} may import {sorted(WINGS[src]) or "no wing"})')
    assert not bad, 'imports against the wings table:\n' + '\n'.join(bad)


def test_every_replay_module_is_in_a_wing_or_on_top():
    loose = [p.name for p in (ROOT / 'replay').glob('*.py') if p.stem not in TOP_MODULES]
    assert not loose, f'modules directly under replay/ outside every wing: {loose}'
    dirs = {p.name for p in (ROOT / 'replay').iterdir() if (p / '__init__.py').exists()}
    assert dirs == set(WINGS), (
        f'replay subpackages {sorted(dirs)} against the table {sorted(WINGS)}'
    )


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph (as a closed path of nodes), or ``None`` (iterative DFS)."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    for root in sorted(graph):
        if state.get(root):
            continue
        stack = [(root, iter(sorted(graph[root])))]
        path = [root]
        state[root] = 1
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                stack.pop()
                path.pop()
                state[node] = 2
            elif state.get(child) == 1:
                return [*path[path.index(child) :], child]
            elif not state.get(child):
                state[child] = 1
                path.append(child)
                stack.append((child, iter(sorted(graph.get(child, ())))))
    return None


def import_graph() -> tuple[dict[str, set[str]], dict[tuple[str, str], Import]]:
    modules = project_modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    first: dict[tuple[str, str], Import] = {}
    for i in all_imports():
        # a package's own __init__ importing its modules is not an arrow back to it
        if i.target in modules and i.target != i.source and not i.source.startswith(i.target + '.'):
            graph[i.source].add(i.target)
            first.setdefault((i.source, i.target), i)
    return graph, first


def test_no_import_cycle():
    graph, first = import_graph()
    cycle = _find_cycle(graph)
    if cycle:
        lines = [first[(a, b)].where() for a, b in itertools.pairwise(cycle)]
        pytest.fail('import cycle ' + ' → '.join(cycle) + ':\n' + '\n'.join(lines))


def test_the_cycle_finder_finds_a_planted_cycle():
    assert _find_cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': set()}) == ['a', 'b', 'c', 'a']
    assert _find_cycle({'a': {'b'}, 'b': {'c'}, 'c': set()}) is None


def docs_wing_table() -> dict[str, set[str]]:
    """The wings table of ``docs/architecture.md``: ``| `wing` | holds | may import |`` rows."""
    text = (ROOT / 'docs' / 'architecture.md').read_text()
    table = {}
    for m in re.finditer(r'^\| `replay/(\w+)/` \|[^|]*\| ([^|]*)\|$', text, re.M):
        table[m.group(1)] = set(re.findall(r'`(\w+)`', m.group(2)))
    return table


def test_docs_table_is_the_tested_table():
    assert docs_wing_table() == WINGS
