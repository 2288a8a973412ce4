"""The import graph of cfindi/, mock/ and ui/ (read with ast, nothing imported): no module
imports itself through others, every import goes in an allowed layer direction (the diagram in
docs/ARCHITECTURE.md), and code outside mock/ reaches the mock only through the ``mock``
namespace (its one seam).

Every import statement counts: module level, inside functions, and under ``TYPE_CHECKING``.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: import name -> source folder of each package tree
PACKAGES = {"cfindi": "cfindi", "cfindi.mock": "mock", "cfindi.ui": "ui"}
MOCK, UI = "cfindi.mock", "cfindi.ui"  # import names of the mock and the GUI

#: layer of a module: the longest matching prefix wins
LAYER_OF = {
    "cfindi": "base", "cfindi.errors": "base", "cfindi.tomlio": "base", "cfindi.frames": "base",
    "cfindi.plotting": "base", "cfindi.params": "base",
    "cfindi.dynamics.rotations": "base",  # quaternion math: frames.py converts with it
    "cfindi.dynamics": "models", "cfindi.control": "models",
    "cfindi.fw": "firmware",
    "cfindi.sim": "sim", "cfindi.logs": "sim", "cfindi.ident": "sim", "cfindi.analysis": "sim",
    "cfindi.link": "link", "cfindi.params.indi_set": "link", "cfindi.params.upload": "link",
    "cfindi.offboard": "flight", "cfindi.mission": "flight",
    MOCK: "mock",
    UI: "gui",
    "cfindi.cli": "apps", "cfindi.bench": "apps", "cfindi.reliability": "apps",
    "cfindi.warmup": "apps",
    "cfindi.tune": "procedures", "cfindi.swarm": "procedures",
    # entry points (argument parsing, process start, kernel warm-up) sit with the applications
    MOCK + ".cli": "apps", MOCK + ".cli_groups": "apps", MOCK + ".__main__": "apps",
    UI + ".app": "apps",
}

#: layer -> the layers its modules may import (besides its own)
ALLOWED = {
    "base": set(),
    "models": {"base"},
    "firmware": {"base", "models"},
    "sim": {"base", "models", "firmware"},
    "link": {"base", "firmware"},
    "flight": {"base", "models", "firmware", "sim", "link"},
    "mock": {"base", "models", "firmware", "sim"},
    "procedures": {"base", "models", "firmware", "sim", "link", "flight"},
    "gui": {"base", "models", "firmware", "sim", "link", "flight", "procedures", "mock"},
    "apps": {"base", "models", "firmware", "sim", "link", "flight", "procedures", "mock", "gui"},
}


def _modules(root: Path) -> dict[str, Path]:
    out = {}
    for pkg, folder in PACKAGES.items():
        for p in (root / folder).rglob("*.py"):
            if "__pycache__" in p.parts:
                continue
            name = ".".join([pkg, *p.relative_to(root / folder).with_suffix("").parts])
            out[name.removesuffix(".__init__")] = p
    return out


def _resolve(name: str, mods: dict[str, Path]) -> str | None:
    parts = name.split(".")
    while parts and ".".join(parts) not in mods:
        parts.pop()
    return ".".join(parts) if parts else None


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """module -> the project modules it imports (``from pkg import sub`` counts as pkg.sub)."""
    mods = _modules(root)
    graph: dict[str, set[str]] = {}
    for mod, path in mods.items():
        targets: set[str] = set()
        is_pkg = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = mod.split(".")[: len(mod.split(".")) - node.level + (1 if is_pkg else 0)]
                    src = ".".join(base + ([node.module] if node.module else []))
                else:
                    src = node.module or ""
                names = [f"{src}.{a.name}" if f"{src}.{a.name}" in mods else src
                         for a in node.names]
            else:
                continue
            for n in names:
                r = _resolve(n, mods)
                if r is not None and r != mod:
                    targets.add(r)
        graph[mod] = targets
    return graph


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph.get(start, ()))))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def layer(mod: str) -> str:
    parts = mod.split(".")
    while parts:
        key = ".".join(parts)
        if key in LAYER_OF:
            return LAYER_OF[key]
        parts.pop()
    raise KeyError(mod)


def layer_violations(graph: dict[str, set[str]]) -> list[str]:
    bad = []
    for a, targets in sorted(graph.items()):
        for b in sorted(targets):
            la, lb = layer(a), layer(b)
            if la != lb and lb not in ALLOWED[la]:
                bad.append(f"{a} ({la}) imports {b} ({lb})")
            if not (a == MOCK or a.startswith(MOCK + ".")) and b.startswith(MOCK + "."):
                bad.append(f"{a} imports {b}: outside mock/ import only from the mock namespace")
    return bad


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    # a source-tree test: `dev.py installed` does not run it against the wheel
    assert all((ROOT / folder).is_dir() for folder in PACKAGES.values()), ROOT
    return import_graph()


def test_no_import_cycles(graph) -> None:
    assert find_cycles(graph) == []


def test_imports_follow_the_layer_diagram(graph) -> None:
    assert layer_violations(graph) == []


def test_every_module_has_a_layer(graph) -> None:
    for mod in graph:
        assert layer(mod) in ALLOWED


def test_checker_finds_a_cycle_and_a_wrong_direction(tmp_path) -> None:
    # a tree with a -> b -> a, and the core importing the mock and the CLI
    (tmp_path / "cfindi" / "sim").mkdir(parents=True)
    (tmp_path / "mock").mkdir()
    (tmp_path / "ui").mkdir()
    for f in ("cfindi/__init__.py", "cfindi/sim/__init__.py", "mock/__init__.py", "ui/__init__.py"):
        (tmp_path / f).write_text("")
    (tmp_path / "cfindi/sim/a.py").write_text("from cfindi.sim import b\n")
    (tmp_path / "cfindi/sim/b.py").write_text("def f():\n    from . import a\n")
    (tmp_path / "cfindi/frames.py").write_text(f"import {MOCK}.server\n")
    (tmp_path / "mock/server.py").write_text("from cfindi.cli import main\n")
    (tmp_path / "cfindi/cli").mkdir()
    (tmp_path / "cfindi/cli/__init__.py").write_text("")
    (tmp_path / "cfindi/cli/main.py").write_text("")
    g = import_graph(tmp_path)
    assert find_cycles(g) == [["cfindi.sim.a", "cfindi.sim.b"]]
    bad = layer_violations(g)
    assert f"cfindi.frames (base) imports {MOCK}.server (mock)" in bad
    assert f"{MOCK}.server (mock) imports cfindi.cli.main (apps)" in bad
    assert any("mock namespace" in b for b in bad)


#: firmware log/param groups (cfindi/fw/names.py, toc.py, link_names.py)
_FW_NAME = __import__("re").compile(
    r"^(ctrlINDI|posCtrlIndi|stateEstimate|stateEstimateZ|stabilizer|motor|pm|sys|supervisor|"
    r"commander|kalman|acc|gyro|ctrltarget|controller|pwm|health|deck|locSrv)\.")
#: the core library: the layers the ground station and the simulator are built from
_CORE_LAYERS = {"base", "models", "firmware", "sim", "link", "flight"}


def _code_strings(path: Path) -> list[tuple[int, str]]:
    """String constants of a module, docstrings left out."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docs.add(id(body[0].value))
    return [(n.lineno, n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


def test_core_spells_firmware_names_only_in_fw(graph) -> None:
    found = []
    for mod, path in _modules(ROOT).items():
        if layer(mod) in _CORE_LAYERS and not mod.startswith("cfindi.fw"):
            found += [f"{mod}:{line}: {s!r}" for line, s in _code_strings(path) if _FW_NAME.match(s)]
    assert found == []
