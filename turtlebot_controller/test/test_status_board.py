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
