"""The package's modules import each other without a cycle, function-local imports included:
a cycle hides an order dependence that breaks as soon as one import moves to module level."""

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "python" / "skillblender"


def import_graph() -> dict[str, set[str]]:
    mods = {p.stem for p in PKG.glob("*.py")}
    graph = {m: set() for m in mods}
    for p in PKG.glob("*.py"):
        for node in ast.walk(ast.parse(p.read_text())):
            names = []
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                names = [node.module.split(".")[0]] if node.module else [a.name for a in node.names]
                names = [n if n in mods else "__init__" for n in names if n != "_native"]
            elif (
                isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("skillblender")
            ):
                rest = node.module.split(".")[1:2]
                names = rest if rest and rest[0] in mods else ["__init__"]
            graph[p.stem] |= set(names) - {p.stem, "_native"}
    return graph


def test_no_module_imports_itself_through_others():
    graph = import_graph()
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(m, path):
        state[m] = 1
        for n in sorted(graph[m]):
            assert state.get(n) != 1, "import cycle: " + " -> ".join([*path[path.index(n) :], n])
            if n not in state:
                visit(n, [*path, n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert {"train", "build", "run_folder", "settings"} <= set(graph)
