"""The package's import graph: acyclic (function-level imports included), public names only across
modules, and ``import jaxplan`` loads neither OMPL, Ray nor Rerun."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "jaxplan"


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in PKG.rglob("*.py")}


def _resolve(name: str, mods: dict[str, Path]) -> str | None:
    """The jaxplan module ``name`` refers to (``jaxplan.a.b`` may be a module or a name in ``jaxplan.a``)."""
    while name:
        if name in mods:
            return name
        name = name.rpartition(".")[0]
    return None


def _imports(path: Path, mods: dict[str, Path], this: str | None = None):
    """(imported module, names imported from it, line) for every import statement, at any depth; and the
    attribute accesses ``alias._name`` on aliases of jaxplan modules."""
    tree = ast.parse(path.read_text())
    this = this or _module_name(path)
    out, aliases = [], {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("jaxplan"):
                    m = _resolve(a.name, mods)
                    out.append((m, [], node.lineno))
                    aliases[a.asname or a.name.split(".")[0]] = a.name if a.asname else "jaxplan"
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0 and node.module.startswith("jaxplan"):
            m = _resolve(node.module, mods)
            names = [a.name for a in node.names]
            for a in node.names:  # `from jaxplan.planning import ompl` imports a module
                sub = f"{node.module}.{a.name}"
                if sub in mods:
                    out.append((sub, [], node.lineno))
                    aliases[a.asname or a.name] = sub
                    names.remove(a.name)
            out.append((m, names, node.lineno))
    private = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases:
            if node.attr.startswith("_") and not node.attr.startswith("__"):
                private.append((f"{aliases[node.value.id]}.{node.attr}", node.lineno))
    return this, out, private


def test_import_graph_is_acyclic():
    mods = _modules()
    graph = {m: set() for m in mods}
    for m, path in mods.items():
        _, imps, _ = _imports(path, mods)
        graph[m] |= {t for t, _, _ in imps if t is not None and t != m}
    # Depth-first search for a back edge; report the cycle.
    state, stack = {}, []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(t):] + [t]))
            if t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_only_public_names_cross_modules():
    mods = _modules()
    bad = []
    files = list(PKG.rglob("*.py")) + list((ROOT / "scripts").glob("*.py"))
    for path in files:
        this, imps, private = _imports(path, mods)
        for target, names, line in imps:
            for n in names:
                if n.startswith("_") and target != this:
                    bad.append(f"{path.relative_to(ROOT)}:{line} imports {target}.{n}")
        for what, line in private:
            bad.append(f"{path.relative_to(ROOT)}:{line} uses {what}")
    assert not bad, "private names used across modules:\n" + "\n".join(bad)


def test_the_checker_sees_violations(tmp_path):
    """The two rules above can fail: a planted cycle and a planted private import are found."""
    mods = {"jaxplan.a": tmp_path / "a.py", "jaxplan.b": tmp_path / "b.py"}
    (tmp_path / "a.py").write_text("from jaxplan.b import _hidden\n")
    (tmp_path / "b.py").write_text("def f():\n    import jaxplan.a as a\n    return a._x\n")
    _, imps_a, _ = _imports(mods["jaxplan.a"], mods, "jaxplan.a")
    _, imps_b, priv_b = _imports(mods["jaxplan.b"], mods, "jaxplan.b")
    assert ("jaxplan.b", ["_hidden"], 1) in imps_a
    assert any(t == "jaxplan.a" for t, _, _ in imps_b)  # function-level import: b -> a, and a -> b: a cycle
    assert priv_b == [("jaxplan.a._x", 3)]


def test_import_loads_no_planner_backend():
    code = ("import sys, jaxplan\n"
            "heavy = [m for m in ('ompl', 'ray', 'rerun', 'torch', 'orbax', 'viser', 'trimesh', 'coal')\n"
            "         if m in sys.modules]\n"
            "print(heavy)\nassert not heavy, heavy\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
