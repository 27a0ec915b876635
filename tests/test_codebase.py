"""The shape of the code a newcomer carries on: module size, import cycles, commit subjects.

The import graph counts every ``import`` of a fabgen module, at the top of a file or inside a
function (an import moved into a function to dodge a cycle is still a cycle); only imports
under ``if TYPE_CHECKING:`` are left out, since they never run.
"""

from __future__ import annotations

import ast
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "fabgen"
MAX_MODULE_LINES = 600
MAX_SUBJECT = 72
#: Commit subjects after this one are held to :data:`MAX_SUBJECT` (earlier ones are history).
SUBJECTS_SINCE = "5a4c25e"


def _modules() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the package."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        found[".".join(parts)] = path
    return found


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """ids of the nodes under ``if TYPE_CHECKING:`` blocks."""
    skipped = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skipped.update(id(n) for n in ast.walk(node))
    return skipped


def _imported_names(tree: ast.AST) -> list[str]:
    """Every dotted name an import statement of the tree may load (``from a import b``
    gives ``a.b``, which is module ``a.b`` or a name in ``a``)."""
    skipped = _type_checking_nodes(tree)
    names = []
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names += [f"{node.module}.{alias.name}" for alias in node.names]
        elif isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
    return names


def import_graph() -> dict[str, set[str]]:
    """Module -> the fabgen modules it imports."""
    modules = _modules()

    def owner(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    graph = {}
    for name, path in modules.items():
        targets = {owner(n) for n in _imported_names(ast.parse(path.read_text()))}
        graph[name] = {t for t in targets if t is not None and t != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        top = stack.pop()
                        on_stack.discard(top)
                        component.append(top)
                        if top == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
            elif child not in index:
                index[child] = low[child] = len(index)
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(graph[child]))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return found


def test_cycle_finder_finds_a_cycle_through_a_function_level_import():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert cycles(graph) == [["a", "b", "c"]]
    tree = ast.parse(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from fabgen.x import Y\n"
        "def f():\n    from fabgen.z import w\n"
    )
    assert "fabgen.z.w" in _imported_names(tree)
    assert "fabgen.x.Y" not in _imported_names(tree)


def test_no_import_cycles():
    graph = import_graph()
    found = cycles(graph)
    said = [
        " <-> ".join(c) + ": " + "; ".join(f"{m} imports {sorted(graph[m] & set(c))}" for m in c)
        for c in found
    ]
    assert not found, "import cycles:\n" + "\n".join(said)


#: What each layer may import besides itself (CONTRIBUTING.md, "Layers"): the numpy layers
#: nothing above them; ``fabgen`` is the package's ``__version__``.
LAYER_IMPORTS = {
    "geometry": {"errors"},
    "kinematics": {"errors", "geometry"},
    "fabrication": {"errors", "geometry", "kinematics", "palette", "gc_pause"},
    "export": {
        "fabgen",
        "errors",
        "geometry",
        "kinematics",
        "fabrication",
        "palette",
        "atomic",
        "gc_pause",
    },
    "config": {"fabgen", "errors", "figures", "sweep"},
}


def _layer(module: str) -> str:
    return module.split(".")[1] if "." in module else module


def test_layers_import_only_what_lies_below():
    wrong = [
        f"{m} imports {t}"
        for m, targets in sorted(import_graph().items())
        if (layer := _layer(m)) in LAYER_IMPORTS
        for t in sorted(targets)
        if _layer(t) != layer and _layer(t) not in LAYER_IMPORTS[layer]
    ]
    assert not wrong, "imports across the layers:\n" + "\n".join(wrong)


def test_no_library_module_over_the_limit():
    long = {
        str(p.relative_to(ROOT)): n
        for p in PACKAGE.rglob("*.py")
        if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES
    }
    assert not long, f"modules over {MAX_MODULE_LINES} lines (split along their seams): {long}"


def _git(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)


def test_commit_subjects_are_short():
    """Subjects of at most 72 characters (CONTRIBUTING.md); the story goes in the body."""
    if shutil.which("git") is None or _git("rev-parse", "HEAD").returncode != 0:
        pytest.skip("not a git checkout")
    known = _git("cat-file", "-e", f"{SUBJECTS_SINCE}^{{commit}}").returncode == 0
    span = [f"{SUBJECTS_SINCE}..HEAD"] if known else ["-1", "HEAD"]  # a shallow clone
    subjects = _git("log", "--format=%h %s", *span).stdout.splitlines()
    long = [s for s in subjects if len(s.split(" ", 1)[1]) > MAX_SUBJECT]
    assert not long, f"commit subjects over {MAX_SUBJECT} characters:\n" + "\n".join(long)
