"""The status line of a swarm of controllers."""
import json

from turtlebot_controller.status import StatusBoard, status_topic


def status(robot, **kw):
    return json.dumps({"robot": robot, "driving": True, "missing": [], "protecting": False, "events": 0,
                       "problem": None, **kw})


def test_status_line_counts_driving_robots_stale_inputs_and_protection_events():
    board = StatusBoard([0, 1, 2])
    board.update(status(0, events=2, protecting=True))
    board.update(status(1, driving=False, missing=["odom"]))
    board.update("not json")
    board.update(status(7))  # not one of ours
    line = board.line()
    assert line.startswith("1/3 robots driving; inputs fresh 1/3; protection events 2 (1 turning)")
    assert "no status from robot 2" in line and "robot 1 waits for odom" in line
    assert status_topic("/robot_4") == "/robot_4/turtlebot_controller/status"


def test_liveness_names_the_silent_robot_and_topic():
    from turtlebot_controller.status import Liveness

    live = Liveness([0, 1], ("pose", "odom"), timeout=1.0)
    for kind in ("pose", "odom"):
        live.heard(0, kind, 10.0)
    live.heard(1, "pose", 10.0)
    assert live.describe(10.5) == "robot 1 silent: no odom"
    live.heard(1, "odom", 10.5)
    assert live.describe(10.9) == "every robot's pose, odom alive"
    assert live.silent(11.2) == {0: ["pose", "odom"], 1: ["pose"]}
