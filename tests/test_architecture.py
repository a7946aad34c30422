"""The layers import downward only (docs/architecture.md): core <- signals <- model <- calib, and no
module imports itself back through others (no import cycles, lazy imports included)."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("core", "signals", "model", "calib")
# what each layer may import from the project (itself included)
ALLOWED = {"core": {"core"}, "signals": {"core", "signals"}, "model": {"core", "signals", "model"},
           "calib": {"core", "signals", "model", "calib"}}


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for layer in LAYERS for p in (ROOT / layer).rglob("*.py")}


def _imports(path: Path, modules: dict[str, Path], this: str | None = None) -> set[str]:
    """Project modules that ``path`` (module ``this``, by default its name in the project) imports
    anywhere in its body (function-level imports too)."""
    this = this or _module_name(path)
    package = this if path.name == "__init__.py" else this.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1] + ([base] if base else []))
            for a in node.names:
                out.add(f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base)
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) in (
                "import_module", "__import__") and node.args and isinstance(node.args[0], ast.Constant):
            out.add(str(node.args[0].value))
    return {m for m in out if m.split(".")[0] in LAYERS}


def _graph():
    modules = _modules()
    return {m: {i for i in _imports(p, modules) if i in modules} for m, p in modules.items()}, modules


def test_layers_import_downward_only():
    graph, modules = _graph()
    bad = []
    for m, path in modules.items():
        layer = m.split(".")[0]
        for target in _imports(path, modules):
            if target.split(".")[0] not in ALLOWED[layer]:
                bad.append(f"{m} imports {target}")
    assert not bad, "\n".join(bad)


def test_no_import_cycles():
    graph, _ = _graph()
    index, low, stack, on, cycles, counter = {}, {}, [], set(), [], [0]

    def strongconnect(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                strongconnect(w)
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
                cycles.append(sorted(comp))

    for v in graph:
        if v not in index:
            strongconnect(v)
    assert not cycles, cycles


def test_the_checker_sees_a_violation(tmp_path):
    # the checker itself: an upward import and a lazy one are both found (the probe, a module of
    # model/ by name, lives in a temporary folder: nothing is written into the project)
    p = tmp_path / "_probe_for_test.py"
    p.write_text("def f():\n    from calib.cli import main\n    import importlib\n    importlib.import_module('calib.report')\n")
    assert {"calib.cli", "calib.report"} <= _imports(p, _modules(), "model._probe_for_test")


def _folder(module: str) -> str:
    """The folder of a calib module: ``calib.study.spec`` -> ``calib.study``. ``calib.cli`` and
    ``calib.__main__`` are the front door of the CLI, a floor above ``calib/commands/`` (which never
    imports it back: ``emit`` lives in ``calib/commands/_options.py``)."""
    parts = module.split(".")
    if parts[:2] in (["calib", "cli"], ["calib", "__main__"]):
        return "calib.cli"
    return ".".join(parts[:2])


def _folder_graph() -> dict[str, set[str]]:
    graph, _ = _graph()
    out: dict[str, set[str]] = {}
    for m, targets in graph.items():
        if m.split(".")[0] != "calib" or m == "calib":
            continue
        a = _folder(m)
        out.setdefault(a, set())
        for t in targets:
            b = _folder(t)
            if t.split(".")[0] == "calib" and t != "calib" and b != a:
                out[a].add(b)
    return out


def _edges_of(graph, a, b):
    modules_graph, _ = _graph()
    return sorted(f"{m} -> {t}" for m, ts in modules_graph.items() for t in ts if _folder(m) == a and _folder(t) == b)


def test_no_folder_cycles_inside_calib():
    graph = _folder_graph()
    seen, cycles = {}, []

    def visit(v, path):
        seen[v] = "active"
        for w in sorted(graph.get(v, ())):
            if seen.get(w) == "active":
                cyc = path[path.index(w):] + [w]
                cycles.append(" -> ".join(cyc) + ": " + "; ".join(
                    e for a, b in zip(cyc, cyc[1:]) for e in _edges_of(graph, a, b)))
            elif w not in seen:
                visit(w, path + [w])
        seen[v] = "done"

    for v in sorted(graph):
        if v not in seen:
            visit(v, [v])
    assert not cycles, "\n".join(cycles)


def test_optimize_knows_only_the_problem():
    # strategies know the problem and a recorder protocol (evaluate, remaining, stop_requested), never the study
    graph = _folder_graph()
    assert "calib.study" not in graph["calib.optimize"], _edges_of(graph, "calib.optimize", "calib.study")
    assert graph["calib.problem"] <= {"calib.common"}, graph["calib.problem"]
