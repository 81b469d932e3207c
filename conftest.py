"""Test session setup shared by every package: an isolated, localhost-only ROS 2 domain."""
import os
import random
import sys
from pathlib import Path

# pytest puts this file's folder (the repository root) first on sys.path; there each package
# folder (e.g. ``swarm_bags/``, which holds the package ``swarm_bags/swarm_bags``) would be
# imported as an empty namespace package instead of the installed package.
_ROOT = str(Path(__file__).resolve().parent)
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _ROOT]

# Tests that start nodes must not see other runs: own domain id, localhost-only discovery.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(1, 100)))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
