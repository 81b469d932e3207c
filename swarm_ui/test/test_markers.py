"""The MarkerArray of the scene: arena, beacons and robots in the world frame."""
from visualization_msgs.msg import Marker

from swarm_interface.workspace import ARENA_DIR
from swarm_robot.arena import load_arena
from swarm_ui.markers import scene_markers
from swarm_ui.scene import SceneState


def test_markers_hold_the_arena_beacons_and_every_seen_robot():
    arena = load_arena(ARENA_DIR / "walls_demo.json")
    scene = SceneState(n_robots=3)
    scene.set_pose(0, 10, 0.0, 0.0, 0.0)
    scene.set_pose(2, 10, 1.0, 1.0, 1.0)
    scene.set_behavior_state({"behaviors": ["come", "stop", "random"], "targets": [[1.0, 1.0], None, None],
                              "beacons": [{"id": "b0", "center": [0.5, 0.5], "radius": 0.3, "behavior": "stop"}]})
    markers = scene_markers(scene, arena, stamp_ns=1_500_000_000).markers
    assert markers[0].action == Marker.DELETEALL
    by_ns = {}
    for m in markers[1:]:
        by_ns.setdefault(m.ns, []).append(m)
        assert m.header.frame_id == "world" and (m.header.stamp.sec, m.header.stamp.nanosec) == (1, 500_000_000)
    assert len(by_ns["walls"][0].points) == 2 * len(arena.walls)
    assert len(by_ns["patches"]) == len(arena.patches) and len(by_ns["spawn"]) == len(arena.spawn_zones)
    assert [m.id for m in by_ns["robots"]] == [0, 2]  # robot 1 has no pose yet
    assert by_ns["ids"][1].text == "2"
    assert by_ns["robots"][0].color.g > by_ns["robots"][0].color.r  # come is green
    assert len(by_ns["beacons"]) == 1 and by_ns["beacons"][0].scale.x == 0.6
