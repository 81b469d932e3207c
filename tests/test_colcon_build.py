"""``colcon build --packages-up-to turtlebot_controller`` in a clean workspace, as on a TurtleBot 4
(turtlebot_controller/README.md, "On a TurtleBot 4 / Build"), and the controller it installs starts.

colcon comes from the package index, in ``build/colcon-venv`` (``make colcon``, pinned by
requirements-colcon.txt): a robot's Python as apt sets it up (ROS 2 Jazzy's rclpy, the message
packages, numpy) plus colcon-common-extensions, and nothing of the project. colcon runs ``setup.py`` with
the Python it runs on, so the installed scripts start on that Python, as ``ros2 run`` starts them on a
robot. The workspace's ``src/swarmgail`` links every package folder of this checkout (and ``ros2_ws``,
``tests``), so the simulator and the trainer are there to be left out; the controller then runs from
``install/`` with ``install/setup.bash`` sourced, in an environment without this process's Kilted paths.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from ros_system import wait_until

from swarm_interface.processes import die_with_parent
from swarm_interface.workspace import ARENA_DIR
from swarm_robot.arena import ArenaError
from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW, OBS_DIM, OBS_LABELS
from swarmgail.ros_env import apply_ros_defaults
from turtlebot_controller.policy_runtime import save_policy
from turtlebot_controller.shared_files import arena_path

ROOT = Path(__file__).resolve().parent.parent
COLCON_VENV = ROOT / "build" / "colcon-venv"
COLCON = COLCON_VENV / "bin" / "colcon"
SOURCES = ("swarm_interface", "swarm_robot", "swarm_sim_node", "swarm_behaviors", "feature_aggregator", "swarm_bags",
           "gail_trainer", "turtlebot_controller", "swarm_ui", "ros2_ws", "tests")
"""The checkout's folders in the workspace (tests/interfaces is COLCON_IGNOREd, as in a clone)."""
ROBOT_SIDE = {"turtlebot_controller", "swarm_interface", "swarm_robot"}
SHARE = Path("install") / "turtlebot_controller" / "share" / "turtlebot_controller"
SCRIPT = Path("install") / "turtlebot_controller" / "lib" / "turtlebot_controller" / "turtlebot_controller"
CLEARED = ("LD_LIBRARY_PATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE", "AMENT_PREFIX_PATH", "PYTHONPATH",
           "COLCON_PREFIX_PATH", "CMAKE_PREFIX_PATH", "VIRTUAL_ENV")
"""This Kilted process's paths (its ROS wheels' bootstrap, conftest.py's test interfaces, .venv): the robot's
Python started with them would load Kilted's libraries or the source tree's packages."""

pytestmark = pytest.mark.skipif(not COLCON.exists(), reason=f"no colcon at {COLCON}: run `make colcon`")


def robot_env(home: Path) -> dict[str, str]:
    """The robot's shell: the colcon venv first on PATH (as an activated venv), this test's domain with
    localhost-only discovery, none of this process's paths, no user colcon configuration."""
    env = apply_ros_defaults(dict(os.environ))
    for name in CLEARED:
        env.pop(name, None)
    env.update(PATH=f"{COLCON_VENV / 'bin'}{os.pathsep}{env.get('PATH', '')}", VIRTUAL_ENV=str(COLCON_VENV),
               COLCON_HOME=str(home), RMW_IMPLEMENTATION="rmw_fastrtps_cpp", PYTHONUNBUFFERED="1")
    return env


def sourced(command: str) -> list[str]:
    """``command`` run by bash after ``source install/setup.bash`` (in the workspace)."""
    return ["bash", "-c", f"source install/setup.bash && {command}"]


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """(workspace, robot environment, colcon's output, build seconds) after the build."""
    ws = tmp_path_factory.mktemp("swarm_ws")
    src = ws / "src" / "swarmgail"
    src.mkdir(parents=True)
    for name in SOURCES:
        (src / name).symlink_to(ROOT / name, target_is_directory=True)
    env = robot_env(ws / "colcon_home")
    t0 = time.monotonic()
    build = subprocess.run([str(COLCON), "build", "--packages-up-to", "turtlebot_controller"], cwd=ws, env=env,
                           stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=300)
    seconds = time.monotonic() - t0
    assert build.returncode == 0, f"colcon build failed:\n{build.stdout[-4000:]}\n{build.stderr[-4000:]}"
    print(f"colcon build --packages-up-to turtlebot_controller: {seconds:.1f} s")
    return ws, env, build.stdout, seconds


def still_policy(path) -> None:
    """An exported 10-64-64-2 policy whose mean action is always (0, 0)."""
    rng = np.random.default_rng(0)
    weights = [rng.normal(size=(64, OBS_DIM)), rng.normal(size=(64, 64)), np.zeros((2, 64))]
    biases = [np.zeros(64), np.zeros(64), -2 * ACTION_LOW / (ACTION_HIGH - ACTION_LOW) - 1]
    save_policy(path, weights=weights, biases=biases, activation="tanh", obs_labels=OBS_LABELS,
                action_low=ACTION_LOW, action_high=ACTION_HIGH, metadata={"test": "still"})


def test_colcon_builds_the_controller_and_only_the_packages_it_needs(workspace):
    ws, env, output, _ = workspace
    listed = subprocess.run([str(COLCON), "list", "--names-only"], cwd=ws, env=env, capture_output=True, text=True,
                            timeout=120, check=True).stdout.split()
    assert {"swarm_sim_node", "gail_trainer", "swarm_ui", "swarmgail", *ROBOT_SIDE} <= set(listed), listed
    assert "Summary: 3 packages finished" in output, output
    assert {p.name for p in (ws / "install").iterdir() if p.is_dir()} == ROBOT_SIDE
    assert {p.name for p in (ws / "build").iterdir() if p.is_dir()} == ROBOT_SIDE
    assert (ws / SCRIPT).is_file() and (ws / SCRIPT).read_text().startswith(f"#!{COLCON_VENV}/bin/python")


def test_the_shipped_arenas_are_installed_under_share(workspace):
    ws = workspace[0]
    shipped = {p.name: p.read_bytes() for p in ARENA_DIR.glob("*.json")}
    installed = {p.name: p.read_bytes() for p in (ws / SHARE / "arenas").glob("*.json")}
    assert shipped and installed == shipped
    assert (ws / SHARE / "package.xml").is_file()


def test_the_install_space_alone_provides_the_robot_packages_and_finds_arenas_by_name(workspace):
    ws, env, _, _ = workspace
    probe = ("import importlib.util, json, swarm_interface, swarm_robot, turtlebot_controller;"
             "from turtlebot_controller.shared_files import arena_path;"
             "print(json.dumps({'files': [m.__file__ for m in (swarm_interface, swarm_robot, turtlebot_controller)],"
             "'simulator': importlib.util.find_spec('swarm_sim_node') is not None,"
             "'arena': str(arena_path('aggregation')), 'arena_json': str(arena_path('dispersion.json'))}))")
    out = subprocess.run(sourced(f'python3 -c "{probe}"'), cwd=ws, env=env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    found = json.loads(out.stdout.strip().splitlines()[-1])
    assert all(Path(f).is_relative_to(ws / "install") for f in found["files"]), found
    assert not found["simulator"], "swarm_sim_node is importable on the robot"
    assert found["arena"] == str(ws / SHARE / "arenas" / "aggregation.json")
    assert found["arena_json"] == str(ws / SHARE / "arenas" / "dispersion.json")


@pytest.mark.ros
def test_the_installed_controller_starts_and_stops_cleanly_on_sigint(workspace, tmp_path):
    ws, env, _, _ = workspace
    still_policy(tmp_path / "policy")
    arena = ws / SHARE / "arenas" / "aggregation.json"
    command = (f"exec {SCRIPT} --ros-args -r __ns:=/robot_0 -p robot:=0 -p policy:={tmp_path / 'policy'} "
               f"-p arena_file:={arena}")
    log_path = tmp_path / "controller.log"
    with open(log_path, "wb") as log:
        controller = subprocess.Popen(sourced(command), cwd=ws, env=env, stdin=subprocess.DEVNULL, stdout=log,
                                      stderr=subprocess.STDOUT, start_new_session=True, preexec_fn=die_with_parent)
    try:
        def standing_still() -> bool:
            assert controller.poll() is None, f"the controller exited: {log_path.read_text()[-3000:]}"
            return "standing still until it has" in log_path.read_text()
        wait_until(standing_still, 60, "the installed controller to log that it waits for its inputs", poll=0.1)
        line = next(x for x in log_path.read_text().splitlines() if "standing still until it has" in x)
        assert "odom" in line and "ground_color" not in line, line  # the arena's virtual ground sensor
        controller.send_signal(signal.SIGINT)
        code = controller.wait(timeout=30)
    finally:
        if controller.poll() is None:
            controller.kill()
            controller.wait(timeout=10)
    text = log_path.read_text()
    assert code == 0, f"the controller stopped with {code}: {text[-3000:]}"
    assert "Traceback" not in text, text


def test_arena_path_takes_paths_as_given_and_names_from_the_checkout(tmp_path, monkeypatch):
    """In this development venv (``pip install -e``: no share directory) a name finds the checkout's arena."""
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    assert arena_path("aggregation") == arena_path("aggregation.json") == ARENA_DIR / "aggregation.json"
    own = tmp_path / "aggregation.json"
    own.write_text("{}")
    assert arena_path(str(own)) == own
    assert arena_path(tmp_path / "missing.json") == tmp_path / "missing.json"  # load_arena names the file
    monkeypatch.chdir(tmp_path)
    assert arena_path("aggregation.json") == Path("aggregation.json")  # an existing relative file wins
    with pytest.raises(ArenaError, match=r"no arena file 'nowhere'.*shipped: .*aggregation"):
        arena_path("nowhere")
