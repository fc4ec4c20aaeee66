"""The layout is the architecture: the import graph of ``rc_agents`` and ``rc_envs``, read from the
source (every ``import``, at module level or inside a function), has no cycle; ``rc_envs`` imports
nothing from ``rc_agents``; the agents' wing (``rc_agents/*.py``) imports nothing from the
experiment tooling (``rc_agents/experiments/``)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("rc_agents", "rc_envs")
EXPERIMENTS = "rc_agents.experiments"


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {
    module_name(p): p for package in PACKAGES for p in sorted((ROOT / package).rglob("*.py"))
}


def resolve(name: str) -> str | None:
    """The project module that ``import name`` runs last (a package's ``__init__`` for a name
    inside it), None outside the project."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def imports(module: str) -> set[str]:
    """The project modules that ``module``'s source imports."""
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{anchor}.{base}" if base else anchor
            # ``from pkg import sub`` imports the submodule pkg.sub where there is one
            names += [f"{base}.{alias.name}" for alias in node.names]
    found = {resolve(n) for n in names}
    return {m for m in found if m is not None and m != module}


GRAPH = {m: imports(m) for m in MODULES}


def test_the_graph_reads_every_module():
    assert {"rc_agents.rc_td3", "rc_agents.experiments.report", "rc_envs.spec"} <= set(GRAPH)
    assert "rc_agents.experiments.grouping" in GRAPH["rc_agents.experiments.figures"]
    assert "rc_agents.session" in GRAPH["rc_agents.rc_td3"]


def test_no_import_cycle():
    state: dict[str, str] = {}  # "open" while on the DFS stack, "done" after
    cycles = []

    def visit(module: str, stack: list[str]) -> None:
        state[module] = "open"
        for dep in sorted(GRAPH[module]):
            if state.get(dep) == "open":
                cycles.append(" -> ".join([*stack[stack.index(dep) :], dep]))
            elif dep not in state:
                visit(dep, [*stack, dep])
        state[module] = "done"

    for module in sorted(GRAPH):
        if module not in state:
            visit(module, [module])
    assert cycles == []


def test_rc_envs_imports_nothing_from_rc_agents():
    bad = {
        m: sorted(d for d in deps if d.split(".")[0] == "rc_agents")
        for m, deps in GRAPH.items()
        if m.split(".")[0] == "rc_envs"
    }
    assert {m: d for m, d in bad.items() if d} == {}


def test_the_agents_wing_imports_nothing_from_the_experiments():
    def tooling(m: str) -> bool:
        return m == EXPERIMENTS or m.startswith(EXPERIMENTS + ".")

    wing = [m for m in GRAPH if m.split(".")[0] == "rc_agents" and not tooling(m)]
    assert "rc_agents.rc_td3" in wing and "rc_agents.sb3" in wing
    bad = {m: sorted(d for d in GRAPH[m] if tooling(d)) for m in wing}
    assert {m: d for m, d in bad.items() if d} == {}
