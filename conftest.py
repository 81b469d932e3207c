"""Test session setup shared by every package: an isolated, localhost-only ROS 2 domain, and the
test-only interface packages built by ``make interfaces`` (build/interfaces/install)."""
import ctypes
import os
import random
import sys
from pathlib import Path

# pytest puts this file's folder (the repository root) first on sys.path; there each package
# folder (e.g. ``swarm_bags/``, which holds the package ``swarm_bags/swarm_bags``) would be
# imported as an empty namespace package instead of the installed package.
_ROOT = str(Path(__file__).resolve().parent)
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _ROOT]


def _domain_id() -> int:
    """This test process's domain id: the given ROS_DOMAIN_ID, else a random one per run; a
    pytest-xdist worker adds its index to the one it inherits from the controlling process, so
    the workers of one run never share a domain."""
    given = os.environ.get("ROS_DOMAIN_ID")
    base = int(given) if given else random.Random(os.getpid()).randint(1, 101)
    worker = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw"))
    return (base - 1 + worker) % 101 + 1


# Tests that start nodes must not see other runs: own domain id, localhost-only discovery.
os.environ["ROS_DOMAIN_ID"] = str(_domain_id())
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")

INTERFACES = Path(__file__).resolve().parent / "build" / "interfaces" / "install"
"""Prefix of the generated message packages (irobot_create_msgs for the hazard tests)."""


def _use_interfaces(prefix: Path) -> None:
    """Put the generated packages on the paths of this process and of the nodes it starts."""
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    lib = prefix / "lib"
    sys.path.insert(0, str(site))
    for var, value in (("PYTHONPATH", site), ("LD_LIBRARY_PATH", lib), ("AMENT_PREFIX_PATH", prefix)):
        os.environ[var] = os.pathsep.join(filter(None, (str(value), os.environ.get(var))))
    # this process started before LD_LIBRARY_PATH named them: load the libraries by path
    pending = sorted(lib.glob("lib*.so"))
    while pending:  # in dependency order: each round loads those whose dependencies are loaded
        failed = []
        for so in pending:
            try:
                ctypes.CDLL(str(so), mode=ctypes.RTLD_GLOBAL)
            except OSError:
                failed.append(so)
        if len(failed) == len(pending):
            raise OSError(f"cannot load {[f.name for f in failed]} from {lib}: rebuild with `make interfaces`")
        pending = failed


if (INTERFACES / ".built").is_file():
    _use_interfaces(INTERFACES)
