"""Bags for the bag library's tests: small bags of real serialised interface messages, written with
the project's writer (no ROS graph).

Imported by bare name (``from bag_fixtures import make_bag``): pytest puts this folder on ``sys.path``.
"""
from __future__ import annotations

from pathlib import Path


def make_bag(path: Path, *, n_robots: int = 2, mission: str = "foraging", steps: int = 30, dt: float = 0.1,
             skip_topics: tuple[str, ...] = (), chunk_size: int = 4096, close: bool = True,
             clock_at: dict[int, float] | None = None, stamp_lag: dict[int, float] | None = None,
             skip_steps: range | tuple = (), flush_period: float = 0.5):
    """Write a small bag of real serialized interface messages (no ROS graph needed); returns the writer.

    Robot i sits at x = 0.4 i, moving with v = 0.01 * step; rewards are 1 per control step.
    Faults: ``clock_at`` {step: /clock value s} (a second simulator's clock), ``stamp_lag``
    {step: s} poses and odometry stamped that much before they are logged, ``skip_steps``
    steps of which nothing is recorded. ``flush_period`` of the writer (a long one: chunks closed by size only).
    """
    from geometry_msgs.msg import PoseStamped, Twist
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Bool, Float32, Float32MultiArray, String, UInt8

    from swarm_bags.session import Session, read_arena_file
    from swarm_bags.writer import BagWriter
    from swarm_interface import topics as T
    from swarm_interface.workspace import ARENA_DIR

    session = Session(mission=mission, arena=read_arena_file(ARENA_DIR / f"{mission}.json"), n_robots=n_robots,
                      seed=5, source="test")
    writer = BagWriter(path, chunk_size=chunk_size, flush_period=flush_period)
    writer.set_custom_data("swarmgail.session", session.to_json())
    for topic, msgtype in {T.SESSION: T.STRING, **T.interface_topics(n_robots)}.items():
        if topic not in skip_topics:
            writer.add_topic(topic, msgtype)

    def put(topic, msg, ns):
        if topic not in skip_topics:
            writer.write(topic, serialize_message(msg), ns)

    put(T.SESSION, String(data=session.to_json()), 0)
    from builtin_interfaces.msg import Time

    def time_msg(t_ns: int) -> Time:
        return Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)

    for k in range(steps + 1):
        if k in skip_steps:
            continue
        ns = int(round(k * dt * 1e9))
        clock = Clock(clock=time_msg(int(round((clock_at or {}).get(k, k * dt) * 1e9))))
        put(T.CLOCK, clock, ns)
        stamp = time_msg(ns - int(round((stamp_lag or {}).get(k, 0.0) * 1e9)))
        for i in range(n_robots):
            odom = Odometry()
            odom.header.stamp = stamp
            odom.pose.pose.position.x = 0.4 * i
            odom.twist.twist.linear.x = 0.01 * k
            put(T.robot_topic("odom", i), odom, ns)
            pose = PoseStamped()
            pose.header.stamp = stamp
            pose.pose.position.x = 0.4 * i
            put(T.robot_topic("pose", i), pose, ns)
            twist = Twist()
            twist.linear.x = 0.01 * k
            put(T.robot_topic("cmd_vel", i), twist, ns)
            put(T.robot_topic("bumper", i), Bool(data=False), ns)
            put(T.robot_topic("ground_color", i), UInt8(data=0), ns)
        if k % 10 == 0:
            put(T.FEATURES, Float32MultiArray(data=[0.0] * 23), ns)
            put(T.REWARD, Float32(data=1.0), ns)
        if k == 0:
            put(T.COMMAND, String(data='{"behavior": "stop", "robots": "all"}'), ns)
    if close:
        writer.close()
    else:
        writer.flush()
    return writer


class FullDisk:
    """A small disk under the bag writer: ``free`` bytes for the MCAP file, its disk reserve and metadata.yaml.

    Installed with ``monkeypatch`` on the writer's seams (``McapFile.write_some``, ``McapFile.cut``,
    ``McapFile.allocate``, ``McapFile.release``, ``metadata.write_synced``), it behaves like a full
    file system: a write that does not fit writes what fits, then fails with ENOSPC; an allocation
    that does not fit fails whole; cutting the file and releasing the reserve give the space back.
    ``metadata=False`` refuses metadata.yaml whatever is free (a disk that a competing writer filled).
    """

    def __init__(self, monkeypatch, free: int, *, metadata: bool = True):
        import errno
        import os

        from swarm_bags import metadata as metadata_module
        from swarm_bags.writer import McapFile

        self.free = free
        self.files: dict[object, int] = {}  # MCAP file (McapFile) or reserve (fd) or metadata (path) -> bytes
        self.refused = 0
        full = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_write, real_cut, real_allocate, real_release = (McapFile.write_some, McapFile.cut, McapFile.allocate,
                                                             McapFile.release)
        real_synced = metadata_module.write_synced

        def write_some(file, data, offset):
            room = self.room() + self.files.get(file, 0) - offset
            if room <= 0:
                self.refused += 1
                raise full
            n = real_write(file, data[:room], offset)
            self.files[file] = max(self.files.get(file, 0), offset + n)
            return n

        def cut(file, size):
            real_cut(file, size)
            self.files[file] = size

        def allocate(fd, start, end):
            if end - self.files.get(("reserve", fd), 0) > self.room():
                self.refused += 1
                raise full
            real_allocate(fd, start, end)
            self.files[("reserve", fd)] = end

        def release(file):
            self.files.pop(("reserve", file._reserve_fd), None)
            real_release(file)

        def write_synced(path, data):
            if not metadata or len(data) > self.room():
                self.refused += 1
                path.write_bytes(data[: max(self.room(), 0) // 2])  # a part, as a full disk leaves it
                raise full
            real_synced(path, data)
            self.files[("metadata", path.name)] = len(data)

        monkeypatch.setattr(McapFile, "write_some", write_some)
        monkeypatch.setattr(McapFile, "cut", cut)
        monkeypatch.setattr(McapFile, "allocate", staticmethod(allocate))
        monkeypatch.setattr(McapFile, "release", release)
        monkeypatch.setattr(metadata_module, "write_synced", write_synced)

    def room(self) -> int:
        return self.free - sum(self.files.values())
