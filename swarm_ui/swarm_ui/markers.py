"""The scene as ``visualization_msgs/MarkerArray`` for rviz2 and Foxglove, on :data:`MARKER_TOPIC`.

Everything is in the ``world`` frame (the frame of ``/robot_i/odom`` and the Vicon-named
poses), so a viewer needs no transform: set the fixed frame to ``world``. Namespaces:

=============== ============================================================ ======
ns              what                                                          ids
=============== ============================================================ ======
``bounds``      arena outline (LINE_STRIP, 2 cm)                              0
``walls``       interior walls (LINE_LIST, 3 cm)                              0
``patches``     white / black patches, 5 mm thick (CYLINDER or CUBE)          k
``spawn``       spawn-zone outlines (LINE_STRIP, green)                       k
``beacons``     beacon discs, translucent, colour of their behaviour          k
``robots``      robot bodies (CYLINDER, 0.34 m, colour of their behaviour)    i
``headings``    one segment per robot from its centre along its heading       0
``ids``         robot ids (TEXT_VIEW_FACING)                                  i
=============== ============================================================ ======

Each array starts with a DELETEALL, so removed walls or beacons vanish. Colours by
behaviour are :data:`swarm_ui.page.BEHAVIOR_COLORS` (the page is sent the same table).
"""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from swarm_behaviors.commands import BEHAVIORS
from swarm_interface.ros_messages import split_ns, yaw_to_quaternion
from swarm_interface.topics import WORLD_FRAME
from swarm_robot.arena import Arena
from swarm_robot.robot_model import RADIUS
from swarm_ui.page import BEHAVIOR_COLORS, PATCH_COLORS
from swarm_ui.scene import SceneState

MARKER_TOPIC = "/swarm/markers"


def rgba(hex_color: str, alpha: float = 1.0) -> ColorRGBA:
    r, g, b = (int(hex_color[k:k + 2], 16) / 255.0 for k in (1, 3, 5))
    return ColorRGBA(r=r, g=g, b=b, a=alpha)


def _marker(ns: int | str, marker_id: int, kind: int, stamp, color: ColorRGBA) -> Marker:
    m = Marker()
    m.header.frame_id = WORLD_FRAME
    m.header.stamp = stamp
    m.ns, m.id, m.type, m.action = ns, marker_id, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    m.color = color
    return m


def _outline(shape, z: float = 0.01) -> list[Point]:
    if shape.shape == "circle":
        angles = np.linspace(0.0, 2 * math.pi, 33)
        cx, cy = shape.center
        return [Point(x=cx + shape.radius * math.cos(a), y=cy + shape.radius * math.sin(a), z=z) for a in angles]
    x0, y0, x1, y1 = shape.extent()
    return [Point(x=x, y=y, z=z) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0))]


def _disc(m: Marker, shape, height: float, z: float) -> None:
    """Make ``m`` a flat circle (CYLINDER) or rectangle (CUBE) filling ``shape``."""
    m.pose.position.x, m.pose.position.y, m.pose.position.z = shape.center[0], shape.center[1], z
    if shape.shape == "circle":
        m.type = Marker.CYLINDER
        m.scale.x = m.scale.y = 2 * shape.radius
    else:
        m.type = Marker.CUBE
        m.scale.x, m.scale.y = shape.size
    m.scale.z = height


def scene_markers(scene: SceneState, arena: Arena, *, stamp_ns: int) -> MarkerArray:
    """The arena, beacons and robots of ``scene`` as one MarkerArray stamped ``stamp_ns``."""
    from builtin_interfaces.msg import Time

    sec, nanosec = split_ns(stamp_ns)
    stamp = Time(sec=sec, nanosec=nanosec)
    out = [Marker(action=Marker.DELETEALL)]
    x0, y0, x1, y1 = arena.bounds
    bounds = _marker("bounds", 0, Marker.LINE_STRIP, stamp, rgba("#444444"))
    bounds.scale.x = 0.02
    bounds.points = [Point(x=x, y=y, z=0.01) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0))]
    out.append(bounds)
    if arena.walls:
        walls = _marker("walls", 0, Marker.LINE_LIST, stamp, rgba("#000000"))
        walls.scale.x = 0.03
        walls.points = [Point(x=p[0], y=p[1], z=0.02) for w in arena.walls for p in (w.start, w.end)]
        out.append(walls)
    for k, patch in enumerate(arena.patches):
        m = _marker("patches", k, Marker.CUBE, stamp, rgba(PATCH_COLORS[patch.color]))
        _disc(m, patch, 0.005, 0.0025 + 0.0001 * k)
        out.append(m)
    for k, zone in enumerate(arena.spawn_zones):
        m = _marker("spawn", k, Marker.LINE_STRIP, stamp, rgba("#2ca02c", 0.8))
        m.scale.x = 0.01
        m.points = _outline(zone)
        out.append(m)
    for k, beacon in enumerate(scene.beacons):
        color = BEHAVIOR_COLORS.get(beacon.get("behavior"), BEHAVIOR_COLORS["unknown"])
        m = _marker("beacons", k, Marker.CYLINDER, stamp, rgba(color, 0.3))
        m.pose.position.x, m.pose.position.y, m.pose.position.z = *beacon["center"], 0.01
        m.scale.x = m.scale.y = 2 * float(beacon["radius"])
        m.scale.z = 0.01
        out.append(m)
    seen = np.flatnonzero(scene.pose_ns >= 0)
    if len(seen):
        qz, qw = yaw_to_quaternion(scene.theta[seen])
        names = np.array([*BEHAVIORS, "unknown"])[scene.behavior[seen]]
        headings = _marker("headings", 0, Marker.LINE_LIST, stamp, rgba("#000000"))
        headings.scale.x = 0.02
        for i, z, w, name in zip(seen.tolist(), qz.tolist(), qw.tolist(), names.tolist()):
            x, y = scene.pos[i].tolist()
            body = _marker("robots", i, Marker.CYLINDER, stamp, rgba(BEHAVIOR_COLORS[name]))
            body.pose.position.x, body.pose.position.y, body.pose.position.z = x, y, 0.1
            body.pose.orientation.z, body.pose.orientation.w = z, w
            body.scale.x = body.scale.y = 2 * RADIUS
            body.scale.z = 0.2
            label = _marker("ids", i, Marker.TEXT_VIEW_FACING, stamp, rgba("#ffffff"))
            label.pose.position.x, label.pose.position.y, label.pose.position.z = x, y, 0.3
            label.scale.z = 0.12
            label.text = str(i)
            th = scene.theta[i]
            headings.points += [Point(x=x, y=y, z=0.21),
                                Point(x=x + RADIUS * math.cos(th), y=y + RADIUS * math.sin(th), z=0.21)]
            out += [body, label]
        out.append(headings)
    return MarkerArray(markers=out)
