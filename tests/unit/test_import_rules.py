"""The import rule (DESIGN.md, "Layout"): every part stands alone.

- `shared` (the wire contract) imports nothing above it;
- a service (`services/<name>`) imports `shared`, itself and the simulator's HTTP-free core
  (`sim.core`), never another service, the simulator service or the gateway;
- the gateway imports `shared` and itself;
- the simulator's core imports `shared` and itself; the simulator service adds its core;
- nothing of the product (`shared`, `gateway`, `services`, `sim`, `tools`) imports the
  offline `pipelines` or `experiments`; nothing but `experiments` imports `experiments`.

Every import counts, deferred ones inside functions included: a deferred import is still a
dependency at run time. A second check finds import circles inside each product package.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
FIRST_PARTY = ("shared", "gateway", "services", "sim", "tools", "pipelines", "experiments")
PRODUCT = ("shared", "gateway", "services", "sim", "tools")
OFFLINE = ("pipelines", "experiments")


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(path: Path, module: str) -> list[tuple[int, str]]:
    """(line, absolute module) of every first-party import in the file, relative ones
    resolved against the file's own package."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.extend((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join([*base, node.module] if node.module else base)
            else:
                target = node.module or ""
            # `from pkg import name` may name a module: count both, the rules treat them alike.
            found.append((node.lineno, target))
            found.extend((node.lineno, f"{target}.{alias.name}") for alias in node.names)
    return [(line, name) for line, name in found if name.split(".")[0] in FIRST_PARTY]


def _within(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def allowed(importer: str, imported: str) -> bool:
    top = importer.split(".")[0]
    if _within(imported, "experiments"):
        return top == "experiments"
    if _within(imported, "pipelines"):
        return top in OFFLINE
    if top in OFFLINE or top == "tools":
        return True
    if top == "shared":
        return _within(imported, "shared")
    if top == "gateway":
        return _within(imported, "shared") or _within(imported, "gateway")
    if _within(importer, "sim.core"):
        return _within(imported, "shared") or _within(imported, "sim.core") or imported == "sim"
    if top == "sim":
        return _within(imported, "shared") or _within(imported, "sim")
    if top == "services":
        own = ".".join(importer.split(".")[:2])
        return (
            _within(imported, "shared")
            or _within(imported, own)
            or _within(imported, "sim.core")
            or imported == "services"
        )
    return True


def python_files(root: Path, packages: tuple[str, ...]) -> list[Path]:
    return sorted(p for package in packages for p in (root / package).rglob("*.py"))


def violations(root: Path) -> list[str]:
    """One line per offending import statement, naming the shortest module it breaks on."""
    found = []
    for path in python_files(root, FIRST_PARTY):
        importer = module_name(path, root)
        by_line: dict[int, list[str]] = {}
        for line, imported in imported_modules(path, importer):
            if not allowed(importer, imported):
                by_line.setdefault(line, []).append(imported)
        for line, names in by_line.items():
            culprit = min(names, key=len)
            found.append(f"{path.relative_to(root)}:{line}: {importer} imports {culprit}")
    return sorted(found)


def import_circles(root: Path, packages: tuple[str, ...] = PRODUCT) -> list[list[str]]:
    """Strongly connected groups of more than one module (Tarjan), over every import."""
    modules = {module_name(p, root): p for p in python_files(root, packages)}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        targets = set()
        for _, imported in imported_modules(path, name):
            # A package's __init__ importing its own submodules is not a circle of ideas.
            if imported in modules and imported != name and not _within(imported, name):
                targets.add(imported)
        graph[name] = targets
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in graph[node]:
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            group = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                group.append(member)
                if member == node:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(groups)


def test_the_tree_keeps_the_import_rule() -> None:
    found = violations(REPO_ROOT)
    assert not found, "imports across the rule:\n" + "\n".join(found)


def test_the_product_has_no_import_circles() -> None:
    circles = import_circles(REPO_ROOT)
    assert not circles, "import circles:\n" + "\n".join(" <-> ".join(c) for c in circles)


def _write(root: Path, relative: str, text: str = "") -> None:
    path = root / relative
    path.parent.mkdir(parents=True, exist_ok=True)
    for parent in path.relative_to(root).parents:
        if parent != Path("."):
            (root / parent / "__init__.py").touch()
    path.write_text(text)


@pytest.mark.parametrize(
    ("relative", "source"),
    [
        ("services/planner/engine/x.py", "from services.controller.engine import policy\n"),
        ("services/planner/engine/x.py", "def f():\n    import services.llm.engine.runtime\n"),
        ("services/controller/engine/x.py", "from sim.sessions import SessionStore\n"),
        ("services/controller/engine/x.py", "from sim import stream\n"),
        ("shared/x.py", "from gateway.app import create_app\n"),
        ("sim/core/x.py", "from sim.stream import StreamLoop\n"),
        ("gateway/x.py", "from services.clara.engine import pipeline\n"),
        ("tools/x.py", "from pipelines.vine_eval import report\n"),
        ("sim/x.py", "from experiments.probe import run\n"),
        ("pipelines/x.py", "from experiments.probe import run\n"),
    ],
)
def test_a_bad_import_is_caught(tmp_path: Path, relative: str, source: str) -> None:
    _write(tmp_path, relative, source)
    assert len(violations(tmp_path)) == 1


@pytest.mark.parametrize(
    ("relative", "source"),
    [
        ("services/planner/engine/x.py", "from shared.models.planner import PlanCreate\n"),
        ("services/planner/engine/x.py", "from . import y\nfrom .sub import z\n"),
        ("services/controller/engine/x.py", "from sim.core.tasks import load_task\n"),
        ("sim/routers/x.py", "from sim.sessions import SessionStore\n"),
        ("pipelines/x.py", "from services.planner.engine import search\nimport sim.stream\n"),
        ("tools/x.py", "from gateway.app import create_app\n"),
    ],
)
def test_an_allowed_import_passes(tmp_path: Path, relative: str, source: str) -> None:
    _write(tmp_path, relative, source)
    assert violations(tmp_path) == []


def test_a_relative_import_is_resolved(tmp_path: Path) -> None:
    _write(tmp_path, "services/planner/engine/x.py", "from ...controller import policy\n")
    assert violations(tmp_path) == [
        "services/planner/engine/x.py:1: services.planner.engine.x imports services.controller"
    ]


def test_a_circle_is_found(tmp_path: Path) -> None:
    _write(tmp_path, "shared/a.py", "from shared import b\n")
    _write(tmp_path, "shared/b.py", "def f():\n    from shared.a import g\n")
    _write(tmp_path, "shared/c.py", "from shared import a\n")
    assert import_circles(tmp_path) == [["shared.a", "shared.b"]]


MAX_MODULE_LINES = 450  # "about 400": past it a module must say at its top why it is one


def test_no_product_module_holds_several_ideas_unsaid() -> None:
    long = []
    for path in python_files(REPO_ROOT, PRODUCT):
        text = path.read_text()
        if text.count("\n") > MAX_MODULE_LINES and "One module because" not in text[:3000]:
            long.append(f"{path.relative_to(REPO_ROOT)}: {text.count(chr(10))} lines")
    assert not long, "modules over the size limit with no reason at their top:\n" + "\n".join(long)


HTTP_MODULES = ("fastapi", "starlette", "uvicorn", "shared.problem", "shared.service_app")


def engine_http_imports(root: Path) -> list[str]:
    """Imports of an HTTP framework (or of the problem+json edge) in an engine: the services'
    `engine/` packages and the simulator's core raise domain errors instead."""
    engines = [*sorted((root / "services").glob("*/engine")), root / "sim" / "core"]
    found = []
    for folder in engines:
        for path in sorted(folder.rglob("*.py")):
            tree = ast.parse(path.read_text())
            for node in ast.walk(tree):
                names = []
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                    names = [node.module]
                for name in names:
                    if any(_within(name, m) for m in HTTP_MODULES):
                        found.append(f"{path.relative_to(root)}:{node.lineno}: {name}")
    return found


def test_engines_have_no_http_in_them() -> None:
    found = engine_http_imports(REPO_ROOT)
    assert not found, "HTTP in an engine:\n" + "\n".join(found)


def test_http_in_an_engine_is_caught(tmp_path: Path) -> None:
    _write(tmp_path, "services/clara/engine/stores.py", "from shared.problem import ProblemError\n")
    _write(tmp_path, "sim/core/tasks/base.py", "import fastapi\n")
    assert len(engine_http_imports(tmp_path)) == 2
