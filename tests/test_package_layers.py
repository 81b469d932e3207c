"""The packages' imports point one way: the interface and the robot at the bottom <- simulator,
behaviours, features <- bags <- trainer, UI <- the orchestrator on top; the controller, which runs on a
robot, imports the interface and the robot only. No module imports itself through a circle.

Every ``import`` statement counts, inside functions too: a lazy import is still a dependency.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = {
    "swarm_interface": ROOT / "swarm_interface" / "swarm_interface",
    "swarm_robot": ROOT / "swarm_robot" / "swarm_robot",
    "swarm_sim_node": ROOT / "swarm_sim_node" / "swarm_sim_node",
    "swarm_behaviors": ROOT / "swarm_behaviors" / "swarm_behaviors",
    "feature_aggregator": ROOT / "feature_aggregator" / "feature_aggregator",
    "swarm_bags": ROOT / "swarm_bags" / "swarm_bags",
    "turtlebot_controller": ROOT / "turtlebot_controller" / "turtlebot_controller",
    "gail_trainer": ROOT / "gail_trainer" / "gail_trainer",
    "swarm_ui": ROOT / "swarm_ui" / "swarm_ui",
    "swarmgail": ROOT / "ros2_ws" / "swarmgail",
}
BOTTOM = {"swarm_interface", "swarm_robot"}
ALLOWED = {
    "swarm_interface": set(),
    "swarm_robot": set(),
    "swarm_sim_node": BOTTOM,
    "swarm_behaviors": BOTTOM,
    "feature_aggregator": BOTTOM,
    "swarm_bags": BOTTOM | {"swarm_sim_node", "swarm_behaviors", "feature_aggregator"},
    "turtlebot_controller": BOTTOM,
    "swarm_ui": BOTTOM | {"swarm_sim_node", "swarm_behaviors", "feature_aggregator", "swarm_bags"},
    "gail_trainer": BOTTOM | {"swarm_sim_node", "swarm_behaviors", "feature_aggregator", "swarm_bags",
                              "turtlebot_controller"},
    "swarmgail": BOTTOM | {"swarm_sim_node", "swarm_behaviors", "feature_aggregator", "swarm_bags",
                           "turtlebot_controller", "gail_trainer", "swarm_ui"},
}
"""Which project packages each package may import (README's dependency order)."""


def module_name(package: str, path: Path) -> str:
    rel = path.relative_to(PACKAGES[package]).with_suffix("")
    parts = [package, *rel.parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(name: str, path: Path) -> set[str]:
    """Absolute names of every module ``path`` (module ``name``) imports, at any depth of the code."""
    is_package = path.name == "__init__.py"
    base = name.split(".") if is_package else name.split(".")[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                stem = ".".join(base[:len(base) - node.level + 1])
                target = f"{stem}.{node.module}" if node.module else stem
            else:
                target = node.module
            out.add(target)
            out.update(f"{target}.{alias.name}" for alias in node.names)
    return out


def project_graph() -> dict[str, set[str]]:
    """{module: project modules it imports}; a ``from pkg import name`` edge goes to ``pkg.name`` if that is a
    module."""
    files = {module_name(p, f): f for p, root in PACKAGES.items() for f in root.rglob("*.py")}
    graph = {}
    for name, path in files.items():
        graph[name] = {m for m in imported_modules(name, path) if m in files and m != name}
    return graph


def test_every_package_imports_only_packages_below_it():
    graph = project_graph()
    wrong = []
    for module, targets in graph.items():
        package = module.split(".")[0]
        for target in targets:
            other = target.split(".")[0]
            if other != package and other not in ALLOWED[package]:
                wrong.append(f"{module} imports {target}")
    assert not wrong, "imports against the dependency order:\n" + "\n".join(sorted(wrong))


def test_nothing_imports_the_orchestrator():
    for package, root in PACKAGES.items():
        if package == "swarmgail":
            continue
        for path in root.rglob("*.py"):
            tops = {m.split(".")[0] for m in imported_modules(module_name(package, path), path)}
            assert "swarmgail" not in tops, f"{path.relative_to(ROOT)} imports the orchestrator"


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` (a list of modules, first = last), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def package_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for module, targets in graph.items():
        out.setdefault(module.split(".")[0], set()).update(t.split(".")[0] for t in targets)
    return {p: t - {p} for p, t in out.items()}


def test_no_import_circle_between_modules():
    graph = project_graph()
    for module in list(graph):  # a package's __init__ is imported by each of its modules: not a circle of code
        graph[module] = {t for t in graph[module] if not module.startswith(t + ".")}
    cycle = find_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_no_import_circle_between_packages():
    cycle = find_cycle(package_graph(project_graph()))
    assert cycle is None, "package circle: " + " -> ".join(cycle)


@pytest.mark.parametrize("graph,cycle", [({"a": {"b"}, "b": {"a"}}, ["a", "b", "a"]), ({"a": {"b"}, "b": set()}, None)])
def test_the_circle_finder_finds_circles(graph, cycle):
    assert find_cycle(graph) == cycle


def declared_project_packages(package: str) -> tuple[set[str], set[str]]:
    """(package.xml exec_depend, setup.py install_requires) entries of ``package`` that are project packages."""
    folder = ROOT / ("ros2_ws" if package == "swarmgail" else package)
    xml = folder / "package.xml"
    ament = set(re.findall(r"<exec_depend>(\w+)</exec_depend>", xml.read_text())) if xml.exists() else None
    setup = ast.parse((folder / "setup.py").read_text())
    requires = next(k.value for node in ast.walk(setup) if isinstance(node, ast.Call)
                    for k in node.keywords if k.arg == "install_requires")
    pip = {e.value for e in requires.elts}
    return (ament & set(PACKAGES) if ament is not None else None), pip & set(PACKAGES)


@pytest.mark.parametrize("package", [p for p in PACKAGES if p != "swarmgail"])
def test_every_package_declares_the_project_packages_it_imports(package):
    imports = package_graph(project_graph()).get(package, set())
    ament, pip = declared_project_packages(package)
    assert ament == imports, f"{package}/package.xml declares {sorted(ament)}, imports {sorted(imports)}"
    assert pip == imports, f"{package}/setup.py requires {sorted(pip)}, imports {sorted(imports)}"


def test_the_robot_installs_without_the_simulator():
    ament, pip = declared_project_packages("turtlebot_controller")
    assert ament == pip == {"swarm_interface", "swarm_robot"}
