"""Every package declares the third-party modules it imports: in ``package.xml`` as rosdep keys (what
``rosdep install`` and colcon read on a robot) and in ``setup.py`` ``install_requires`` as pip names (what pip
reads).

Every ``import`` statement of a package's modules counts, inside functions too (a lazy import is still a
dependency); the standard library (``sys.stdlib_module_names``) and the project's own packages
(``tests/test_package_layers.py`` checks those) do not. ROS packages (``rclpy``, ``*_msgs``, ``*_srvs``,
``*_interfaces``, ``ament_*``) are ``exec_depend`` under their own names and are not pip requirements. A
Python module is ``exec_depend`` under the rosdep key of rosdistro's ``rosdep/python.yaml`` (apt
``python3-X``, or ``python3-X-pip`` where rosdep installs it with pip); a module with no key is listed in
:data:`PIP_ONLY` with the reason and named in a ``pip only`` comment of the package.xml.
"""
from __future__ import annotations

import ast
import functools
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("swarm_interface", "swarm_robot", "swarm_sim_node", "swarm_behaviors", "feature_aggregator", "swarm_bags",
            "gail_trainer", "turtlebot_controller", "swarm_ui")
PROJECT = {*PACKAGES, "swarmgail"}

PYTHON_MODULES: dict[str, tuple[str | None, str]] = {
    "numpy": ("python3-numpy", "numpy"),
    "yaml": ("python3-yaml", "pyyaml"),
    "scipy": ("python3-scipy", "scipy"),
    "aiohttp": ("python3-aiohttp", "aiohttp"),
    "torch": ("python3-torch", "torch"),
    "matplotlib": ("python3-matplotlib", "matplotlib"),
    "tqdm": ("python3-tqdm", "tqdm"),
    "gymnasium": ("python3-gymnasium-pip", "gymnasium"),
    "stable_baselines3": ("python3-stable-baselines3-pip", "stable-baselines3"),
    "rosbags": ("python3-rosbags-pip", "rosbags"),
    "mcap": (None, "mcap"),
    "imitation": (None, "imitation"),
    "ray": (None, "ray"),
}
"""Third-party Python modules the packages import: {import name: (rosdep key or None, pip distribution)}."""

PIP_ONLY = {
    "mcap": "no rosdep key: rosdistro has mcap-ros2-support (the ROS 2 message decoder), not the mcap library",
    "imitation": "no rosdep key (GAIL, BC and DAgger: only on the package index)",
    "ray": "no rosdep key (the experiment engine's optional cluster: only on the package index)",
}
"""Modules with no rosdep key: installed with pip (``setup.py`` / ``requirements.txt``) only, and why."""

OPTIONAL = {
    ("turtlebot_controller", "irobot_create_msgs"):
        "imported only when installed (hazards.hazard_vector_type): it is on every TurtleBot 4 (apt) but on no "
        "package index; without it the bumper comes from std_msgs/Bool",
}
"""(package, module) imports that are not dependencies, and why; each is named in a package.xml comment."""


def is_ros_package(name: str) -> bool:
    """Whether ``name`` is a ROS package (its own rosdep key, no pip requirement)."""
    return name == "rclpy" or name.startswith("ament_") or name.endswith(("_msgs", "_srvs", "_interfaces"))


@functools.cache
def third_party_imports(package: str) -> dict[str, list[str]]:
    """{top-level module: ["file:line", ...]} of every third-party import in ``package``'s modules, at any
    depth of the code (its ``test/`` folder and ``setup.py`` left out)."""
    out: dict[str, list[str]] = {}
    for path in sorted((ROOT / package / package).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                if top not in sys.stdlib_module_names and top not in PROJECT:
                    out.setdefault(top, []).append(f"{path.relative_to(ROOT)}:{node.lineno}")
    return out


def manifest(package: str) -> tuple[set[str], str]:
    """(the run dependencies of ``package``'s package.xml: exec_depend and depend, its comments' text)."""
    text = (ROOT / package / "package.xml").read_text()
    keys = {e.text.strip() for e in ET.fromstring(text).iter() if e.tag in ("exec_depend", "depend") and e.text}
    return keys, " ".join(re.findall(r"<!--(.*?)-->", text, flags=re.S))


def pip_name(requirement: str) -> str:
    """A requirement's distribution name, normalised (PEP 503)."""
    return re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9._-]+", requirement.strip())[0]).lower()


def install_requires(package: str) -> set[str]:
    """The normalised names in ``package``'s setup.py ``install_requires``."""
    setup = ast.parse((ROOT / package / "setup.py").read_text())
    requires = next(k.value for node in ast.walk(setup) if isinstance(node, ast.Call)
                    for k in node.keywords if k.arg == "install_requires")
    return {pip_name(ast.literal_eval(e)) for e in requires.elts}


def rosdep_key(module: str) -> str | None:
    return module if is_ros_package(module) else PYTHON_MODULES[module][0]


@pytest.mark.parametrize("package", PACKAGES)
def test_every_imported_module_is_known(package):
    unknown = {m: where for m, where in third_party_imports(package).items()
               if not is_ros_package(m) and m not in PYTHON_MODULES and (package, m) not in OPTIONAL}
    assert not unknown, (f"{package} imports modules missing from PYTHON_MODULES (add each with its rosdep key "
                         f"from rosdistro's rosdep/python.yaml, or None and a PIP_ONLY reason): {unknown}")


@pytest.mark.parametrize("package", PACKAGES)
def test_package_xml_declares_every_import(package):
    keys, comments = manifest(package)
    missing = []
    for module, where in sorted(third_party_imports(package).items()):
        if (package, module) in OPTIONAL:
            if module not in comments:
                missing.append(f"{module} (optional: name it in a comment) imported at {where[0]}")
            continue
        key = rosdep_key(module) if (is_ros_package(module) or module in PYTHON_MODULES) else None
        if key is None:
            if module in PIP_ONLY and not re.search(rf"pip only[^>]*\b{module}\b", comments):
                missing.append(f"{module} (pip only: name it in a '<!-- pip only, ...' comment) imported at {where[0]}")
        elif key not in keys:
            missing.append(f"<exec_depend>{key}</exec_depend> ({module}, imported at {', '.join(where[:3])})")
    assert not missing, f"{package}/package.xml lacks:\n" + "\n".join(missing)


@pytest.mark.parametrize("package", PACKAGES)
def test_setup_py_requires_every_python_import(package):
    requires = install_requires(package)
    missing = [f"{PYTHON_MODULES[m][1]} ({m}, imported at {where[0]})"
               for m, where in sorted(third_party_imports(package).items())
               if m in PYTHON_MODULES and pip_name(PYTHON_MODULES[m][1]) not in requires]
    assert not missing, f"{package}/setup.py install_requires lacks: {', '.join(missing)}"


@pytest.mark.parametrize("package", PACKAGES)
def test_no_python_dependency_is_declared_but_not_imported(package):
    """A stale rosdep key or pip requirement installs a module nobody imports (ROS message packages are not
    checked: swarm_interface.topics imports message types by name too)."""
    imported = set(third_party_imports(package))
    keys, _ = manifest(package)
    by_key = {key: m for m, (key, _) in PYTHON_MODULES.items() if key}
    by_pip = {pip_name(pip): m for m, (_, pip) in PYTHON_MODULES.items()}
    stale_keys = sorted(k for k in keys if k.startswith("python3-") and by_key.get(k) not in imported)
    stale_pip = sorted(r for r in install_requires(package) - {pip_name(p) for p in PROJECT}
                       if by_pip.get(r) not in imported)
    assert not stale_keys, f"{package}/package.xml declares {stale_keys}, which nothing imports"
    assert not stale_pip, f"{package}/setup.py requires {stale_pip}, which nothing imports"


def test_the_tables_agree():
    assert set(PIP_ONLY) == {m for m, (key, _) in PYTHON_MODULES.items() if key is None}
    assert all(key.startswith("python3-") for key, _ in PYTHON_MODULES.values() if key)
    imported = {m for p in PACKAGES for m in third_party_imports(p)}
    assert set(PYTHON_MODULES) <= imported, f"unused entries: {set(PYTHON_MODULES) - imported}"
    assert all(m in third_party_imports(p) for p, m in OPTIONAL)


def test_the_scan_sees_imports_inside_functions_and_leaves_out_the_standard_library():
    trainer = third_party_imports("gail_trainer")
    assert "ray" in trainer and "matplotlib" in trainer  # imported inside functions only
    assert not {"json", "os", "__future__"} & set(trainer)
    assert set(third_party_imports("swarm_robot")) == {"numpy"}
