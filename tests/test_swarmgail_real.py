"""``swarmgail real``: checks every robot's topics (naming a silent one) and records the session.

The simulator node stands in for two real robots and their motion-capture bridge.
"""
import subprocess
import sys

import pytest

from ros_system import SIM, running_nodes
from swarm_bags.reader import read_bag

pytestmark = pytest.mark.ros


def swarmgail_real(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "swarmgail.cli", "real", "--mission", "aggregation", *args],
                          capture_output=True, text=True, timeout=120)


def test_real_session_names_the_silent_robot(tmp_path):
    with running_nodes([SIM], {"swarm_sim": {"robots": 2, "seed": 1}}, tmp_path / "logs"):
        missing = swarmgail_real("--robots", "0,1,2", "--wait", "15")
    assert missing.returncode == 1, missing.stdout + missing.stderr
    assert "robot 2 silent: no pose, odom, scan" in missing.stderr
    assert "robot 0 silent" not in missing.stderr and "robot 1 silent" not in missing.stderr


@pytest.mark.slow
def test_real_session_records_the_live_robots(tmp_path):
    with running_nodes([SIM], {"swarm_sim": {"robots": 2, "seed": 1}}, tmp_path / "logs"):
        ok = swarmgail_real("--robots", "0,1", "--wait", "30", "--duration", "20", "--record", str(tmp_path / "bag"))
        assert ok.returncode == 0, ok.stdout + ok.stderr
        assert "every robot's pose, odom, scan alive" in ok.stdout
    bag = read_bag(tmp_path / "bag")
    assert bag.session.mission == "aggregation" and bag.session.n_robots == 2


def test_real_session_refuses_bad_robot_ids():
    result = swarmgail_real("--robots", "1,3")
    assert result.returncode == 2 and "0..N-1" in result.stderr
