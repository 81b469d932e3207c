"""The hello: what a page is told first, taken from the project's own constants."""
import json

from feature_aggregator.features import FEATURE_LABELS
from swarm_behaviors.commands import BEHAVIORS, TARGETED
from swarm_robot.robot_model import RADIUS, V_MAX
from swarm_ui.page import PATCH_COLORS, hello
from swarm_ui.scene import SceneState


def test_the_hello_carries_what_the_page_would_otherwise_hard_code():
    said = hello(client=3, n_robots=5, url="http://127.0.0.1:8765/")
    assert json.loads(json.dumps(said)) == said
    assert said["type"] == "hello" and said["client"] == 3 and said["robots"] == 5
    assert said["robot_radius"] == RADIUS and said["max_speed"] == V_MAX
    assert said["behaviors"] == list(BEHAVIORS) and set(said["targeted"]) == TARGETED
    assert set(said["colors"]) == {*BEHAVIORS, "unknown"} and said["patch_colors"] == PATCH_COLORS
    assert said["feature_labels"] == list(FEATURE_LABELS)


def test_scene_scale_is_the_unit_of_the_scenes():
    scale = hello(client=1, n_robots=1, url="")["scene_scale"]
    scene = SceneState(n_robots=1)
    scene.set_pose(0, 1, 1.2345, -0.5, 0.25)
    frame = scene.frame(0.0)
    assert (frame["x"], frame["y"], frame["th"]) == ([round(1.2345 * scale)], [-0.5 * scale], [0.25 * scale])
