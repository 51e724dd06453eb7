"""The modules of the Python package import one another without a cycle.

Every import of every module of ``python/flexjoint`` counts, at module level or inside a
function (a function-level import hides a cycle, it does not remove it), and so does
``importlib.import_module`` with a name the source spells out, or an f-string whose fixed part
names a package (``f"flexjoint.commands.{name}"``: any module of that package). A module's own
parent packages, which Python imports before it anyway, are not edges: a package's
``__init__`` that imports its submodules would otherwise be in a cycle with each of them.
"""

import ast
from pathlib import Path

import pytest

PACKAGE_DIR = Path(__file__).resolve().parent.parent / "python" / "flexjoint"


def module_files(root: Path = PACKAGE_DIR) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` file of the package."""
    modules = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        modules[".".join(parts)] = path
    return modules


def _resolve(current: str, is_package: bool, level: int, name: str | None) -> str:
    """The absolute name of ``from <level dots><name> import ...`` written in ``current``."""
    if level == 0:
        return name or ""
    base = current.split(".") if is_package else current.split(".")[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def _dynamic_target(call: ast.Call, current: str, is_package: bool) -> tuple[str, bool] | None:
    """(name, whole package) for ``importlib.import_module(...)`` or ``__import__(...)``."""
    func = call.func
    called = func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else None
    if called not in ("import_module", "__import__") or not call.args:
        return None
    arg = call.args[0]
    if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
        text, whole = arg.value, False
    elif isinstance(arg, ast.JoinedStr) and arg.values and isinstance(arg.values[0], ast.Constant):
        prefix = arg.values[0].value
        if "." not in prefix:
            return None
        text, whole = prefix.rpartition(".")[0], True  # the package the computed name is in
    else:
        return None
    if text.startswith("."):  # relative: needs the package argument, not read here
        return None
    return text, whole


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the modules of the package it imports."""
    known = set(modules) | {"flexjoint._core"}  # the compiled extension

    def within(name: str) -> str | None:
        """``name`` or its longest prefix that is a module of the package."""
        while name and name not in known:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, set[str]] = {}
    for current, path in modules.items():
        is_package = path.name == "__init__.py"
        ancestors = {".".join(current.split(".")[:i]) for i in range(1, current.count(".") + 1)}
        edges: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
            if isinstance(node, ast.Import):
                edges |= {m for alias in node.names if (m := within(alias.name))}
            elif isinstance(node, ast.ImportFrom):
                target = _resolve(current, is_package, node.level, node.module)
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    # A submodule imported by name, or a name taken from the module (a package's
                    # __init__ included) the statement names.
                    edges |= {m for m in [sub if sub in known else within(target)] if m}
            elif isinstance(node, ast.Call) and (found := _dynamic_target(node, current, is_package)):
                name, whole = found
                if whole:
                    edges |= {m for m in known if m.startswith(name + ".")}
                elif m := within(name):
                    edges.add(m)
        graph[current] = edges - ancestors - {current}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a path whose first and last module are the same, or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_the_package_import_graph_has_no_cycle():
    graph = import_graph(module_files())
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_graph_sees_the_imports_that_used_to_form_cycles():
    # The graph is not empty by accident: the edges of the former cycles' other halves are seen,
    # function-level and dynamic ones included.
    graph = import_graph(module_files())
    assert "flexjoint.backends" in graph["flexjoint.api"]
    assert "flexjoint.controller" in graph["flexjoint.backends.loop"]
    assert "flexjoint.plots" in graph["flexjoint.result"]
    assert "flexjoint.backends.mujoco" in graph["flexjoint.backends"]  # inside a function
    assert "flexjoint.commands.tune" in graph["flexjoint.cli"]  # importlib, f-string
    assert "flexjoint._core" in graph["flexjoint.names"]


@pytest.mark.parametrize("where", ["module", "function", "dynamic"])
def test_a_reintroduced_cycle_is_found(tmp_path, where):
    pkg = tmp_path / "flexjoint"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from .a import f\n")
    (pkg / "a.py").write_text("from .sub.b import g\n\ndef f():\n    return g()\n")
    (pkg / "sub" / "__init__.py").write_text("")
    back = {
        "module": "from .. import a\n",
        "function": "def g():\n    from ..a import f\n    return f\n",
        "dynamic": "import importlib\n\ndef g():\n    return importlib.import_module('flexjoint.a')\n",
    }[where]
    (pkg / "sub" / "b.py").write_text(back)
    cycle = find_cycle(import_graph(module_files(pkg)))
    assert cycle is not None and set(cycle) == {"flexjoint.a", "flexjoint.sub.b"}


def test_a_package_init_importing_its_submodules_is_not_a_cycle(tmp_path):
    pkg = tmp_path / "flexjoint"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("from .a import f\nfrom . import b\n")
    (pkg / "a.py").write_text("from . import _core\nfrom .b import g\n")
    (pkg / "b.py").write_text("import flexjoint._core\n")
    graph = import_graph(module_files(pkg))
    assert graph == {"flexjoint": {"flexjoint.a", "flexjoint.b"}, "flexjoint.a": {"flexjoint._core", "flexjoint.b"},
                     "flexjoint.b": {"flexjoint._core"}}
    assert find_cycle(graph) is None
