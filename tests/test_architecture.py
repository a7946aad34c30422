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


def _imports(path: Path, modules: dict[str, Path]) -> set[str]:
    """Project modules that ``path`` imports anywhere in its body (function-level imports too)."""
    this = _module_name(path)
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


def test_the_checker_sees_a_violation():
    # the checker itself: an upward import and a lazy one are both found
    p = ROOT / "model" / "_probe_for_test.py"
    assert not p.exists()
    src = "def f():\n    from calib.cli import main\n    import importlib\n    importlib.import_module('calib.report')\n"
    tree_imports = set()
    try:
        p.write_text(src)
        tree_imports = _imports(p, _modules())
    finally:
        p.unlink()
    assert {"calib.cli", "calib.report"} <= tree_imports
