"""The import graph of nsctrl (and of its generator, derive/ installed as nsctrl.derive):
no circles, no module importing another's private (_underscore) names, and the runtime
not reaching the generator but through nsctrl.derived (issue 18, docs/configuration.md).

Every ``import`` statement counts, also those inside functions (a lazy import still ties
the two modules together), and importing ``a.b.c`` also runs ``a`` and ``a.b``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
ROOTS = {"nsctrl": REPO / "nsctrl", "nsctrl.derive": REPO / "derive"}


def _modules() -> dict[str, Path]:
    found = {}
    for prefix, root in ROOTS.items():
        for path in sorted(root.rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join((prefix, *parts))] = path
    return found


MODULES = _modules()


def _package(name: str) -> str:
    return name if MODULES[name].name == "__init__.py" else name.rpartition(".")[0]


def _absolute(module: str, node: ast.ImportFrom) -> str:
    if not node.level:
        base = node.module or ""
        return "nsctrl.derive" + base[len("derive"):] if base.split(".")[0] == "derive" else base
    package = _package(module).split(".")
    base = ".".join(package[: len(package) - node.level + 1])
    return f"{base}.{node.module}" if node.module else base


def _known(name: str) -> str | None:
    """The nsctrl module ``name`` or the nearest enclosing one."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _with_parents(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts) + 1) if ".".join(parts[:i]) in MODULES]


def _imports(module: str, tree: ast.AST):
    """(imported module, imported names, line) of every import statement of ``module``."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, (), node.lineno
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(module, node)
            for alias in node.names:  # ``from pkg import submodule`` imports the submodule
                sub = f"{base}.{alias.name}"
                yield (sub, (), node.lineno) if sub in MODULES else (base, (alias.name,), node.lineno)


def _module_names(module: str, tree: ast.AST) -> dict[str, str]:
    """Local names bound to nsctrl modules (``from . import fields``, ``import nsctrl.build as b``)."""
    bound = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = _absolute(module, node)
            bound.update({a.asname or a.name: f"{base}.{a.name}" for a in node.names
                          if f"{base}.{a.name}" in MODULES})
        elif isinstance(node, ast.Import):
            bound.update({a.asname: a.name for a in node.names if a.asname and a.name in MODULES})
    return bound


def _private_attributes(module: str, tree: ast.AST, path: Path) -> list[str]:
    """``fields._PATH``: a private name of another module reached as an attribute."""
    bound = _module_names(module, tree)
    return [f"{path.relative_to(REPO)}:{node.lineno}: uses {node.attr} of {bound[node.value.id]}"
            for node in ast.walk(tree)
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
            and node.value.id in bound and node.attr.startswith("_") and not node.attr.startswith("__")]


def _graph():
    edges, private = {}, []
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(), str(path))
        private += _private_attributes(module, tree, path)
        targets = set()
        for target, names, line in _imports(module, tree):
            known = _known(target)
            if known is None:
                continue
            targets.update(t for t in _with_parents(known) if t != module)
            for name in names:
                if name.startswith("_") and not name.startswith("__") and known != module:
                    private.append(f"{path.relative_to(REPO)}:{line}: imports {name} from {known}")
        edges[module] = targets - {m for m in _with_parents(module)}
    return edges, private


EDGES, PRIVATE = _graph()


def _circles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_the_walker_sees_the_modules_and_their_imports():
    """The graph is not empty by accident: known modules and known edges are in it."""
    assert {"nsctrl.spec.reader", "nsctrl.model", "nsctrl.derive.pipeline"} <= set(MODULES)
    assert "nsctrl.spec.reader" in EDGES["nsctrl.spec.planar"]
    assert "nsctrl.spec.ident" in EDGES["nsctrl.derive.pipeline"]
    assert "nsctrl.derive.pipeline" in EDGES["nsctrl.derived"]  # the one lazy way in
    assert _circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    spec = "nsctrl.study.spec"
    found = _private_attributes(spec, ast.parse("from . import fields\nfields._PATH.fullmatch('x')"),
                                MODULES[spec])
    assert found == ["nsctrl/study/spec.py:2: uses _PATH of nsctrl.study.fields"]


def test_no_import_circles():
    assert _circles(EDGES) == []


def test_nothing_in_nsctrl_uses_the_compatibility_module_nsctrl_config():
    assert [m for m, targets in EDGES.items() if "nsctrl.config" in targets] == []


def test_no_module_imports_another_modules_private_names():
    assert PRIVATE == []


def _generator(module: str) -> bool:
    return module == "nsctrl.derive" or module.startswith("nsctrl.derive.")


@pytest.mark.parametrize("module", sorted(m for m in MODULES if not _generator(m)))
def test_the_runtime_reaches_the_generator_only_through_nsctrl_derived(module):
    generator = {m for m in EDGES[module] if _generator(m)}
    assert not generator or module == "nsctrl.derived", (module, generator)
