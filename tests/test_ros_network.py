"""Localhost is private: with the default LOCALHOST range, a participant on the host's external address
(with this host as its static peer) does not discover the nodes the orchestrator starts.

A control node in the test process, started without the orchestrator's profile, shows that the
outsider does discover what listens on every interface (as every node did before the profile).
"""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import textwrap
import time

import pytest
from ros_system import BEHAVIORS, running_nodes

from swarm_interface.spin import BackgroundNode

pytestmark = pytest.mark.ros

OUTSIDER = textwrap.dedent("""
    import json, sys, time
    import rclpy
    rclpy.init()
    node = rclpy.create_node("outsider")
    wanted, deadline, grace = sys.argv[1], time.monotonic() + float(sys.argv[2]), float(sys.argv[3])
    seen, found_at = set(), None
    while time.monotonic() < deadline and (found_at is None or time.monotonic() < found_at + grace):
        rclpy.spin_once(node, timeout_sec=0.1)
        seen |= set(node.get_node_names())
        if found_at is None and wanted in seen:
            found_at = time.monotonic()
    print(json.dumps(sorted(seen)))
""")

OUTSIDER_PROFILE = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com"><profiles>
  <transport_descriptors><transport_descriptor>
    <transport_id>external_only</transport_id><type>UDPv4</type>
    <interfaceWhiteList><address>{address}</address></interfaceWhiteList>
  </transport_descriptor></transport_descriptors>
  <participant profile_name="outsider" is_default_profile="true"><rtps>
    <userTransports><transport_id>external_only</transport_id></userTransports>
    <useBuiltinTransports>false</useBuiltinTransports>
  </rtps></participant>
</profiles></dds>
"""


def external_address() -> str | None:
    """This host's IPv4 address on its default route, None without one (no packet is sent)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.123", 9))
            address = s.getsockname()[0]
        except OSError:
            return None
    return None if address.startswith("127.") or address == "0.0.0.0" else address


def test_a_participant_on_the_external_address_does_not_discover_the_nodes(tmp_path):
    address = external_address()
    if address is None:
        pytest.skip("this machine has no non-loopback IPv4 address to test from")
    profile = tmp_path / "outsider.xml"
    profile.write_text(OUTSIDER_PROFILE.format(address=address))
    outsider_env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_STATIC_PEERS": address,
                    "FASTDDS_DEFAULT_PROFILES_FILE": str(profile)}
    with running_nodes([BEHAVIORS], {"swarm_behaviors": {"robots": 2}}, tmp_path / "logs") as supervisor:
        control = BackgroundNode("open_control")  # this process has no profile: UDP on every interface
        try:
            deadline = time.monotonic() + 60
            while not any(n == "swarm_behaviors" for n in control.node.get_node_names()):
                assert time.monotonic() < deadline, "the behaviours node never came up"
                time.sleep(0.1)
            done = subprocess.run([sys.executable, "-c", OUTSIDER, "open_control", "60", "5"], env=outsider_env,
                                  capture_output=True, text=True, timeout=120)
        finally:
            control.close()
        assert supervisor.exited() is None
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    assert "open_control" in seen, (seen, done.stderr[-2000:])
    assert "swarm_behaviors" not in seen, seen


def test_fastdds_loads_the_localhost_profile_without_an_error(tmp_path):
    """A profile FastDDS cannot parse is ignored whole, and with it the loopback-only transports."""
    from swarmgail.ros_env import write_localhost_profile

    env = {**os.environ, "FASTDDS_DEFAULT_PROFILES_FILE": str(write_localhost_profile(tmp_path / "profile.xml"))}
    done = subprocess.run([sys.executable, "-c", "import rclpy; rclpy.init(); rclpy.create_node('profile_check')"],
                          env=env, capture_output=True, text=True, timeout=60)
    out = done.stdout + done.stderr
    assert done.returncode == 0 and "XMLPARSER" not in out and "Error" not in out, out


SHM_SIZE_CHECK = textwrap.dedent("""
    import os, re, rclpy
    rclpy.init()
    node = rclpy.create_node('shm_check')
    base = 7400 + 250 * int(os.environ['ROS_DOMAIN_ID'])
    maps = {line.split()[-1] for line in open(f'/proc/{os.getpid()}/maps').read().splitlines()}
    ports = [p for p in maps if re.fullmatch(r'/dev/shm/fastdds_port\\d+', p)
             and base <= int(p.rsplit('port', 1)[1]) < base + 250]
    segments = [p for p in maps if re.fullmatch(r'/dev/shm/fastdds_[0-9a-f]{16}', p)]
    print(max(map(os.path.getsize, ports)), max(map(os.path.getsize, segments)))
""")
"""Prints the sizes (bytes) of the largest shared-memory port of its domain and the largest segment that
this participant maps (with discovery off, its own)."""


def test_the_localhost_profile_enlarges_the_shared_memory_ports_and_segment(tmp_path):
    """Issue 10, item 7: at 100 robots a 512-message port and a 512 KiB segment overflowed within a tick;
    the profile's 4,096 messages and 4 MiB must reach FastDDS, judged by the sizes of the participant's
    own port and segment files. Each run gets a domain of its own outside the tests' 1-101, with
    discovery off, so no other participant made them."""
    from swarmgail.ros_env import LOCALHOST_PROFILE, write_localhost_profile

    defaults = tmp_path / "defaults.xml"
    defaults.write_text(LOCALHOST_PROFILE.replace("<port_queue_capacity>4096</port_queue_capacity>", "")
                        .replace("<segment_size>4194304</segment_size>", ""))
    assert "port_queue_capacity" not in defaults.read_text() and "segment_size" not in defaults.read_text()
    sizes = []
    for k, profile in enumerate((defaults, write_localhost_profile(tmp_path / "profile.xml"))):
        domain = 102 + 2 * (int(os.environ["ROS_DOMAIN_ID"]) % 24) + k
        env = {**os.environ, "FASTDDS_DEFAULT_PROFILES_FILE": str(profile), "ROS_DOMAIN_ID": str(domain),
               "ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}
        done = subprocess.run([sys.executable, "-c", SHM_SIZE_CHECK], env=env, capture_output=True, text=True,
                              timeout=60)
        assert done.returncode == 0, done.stderr
        sizes.append([int(v) for v in done.stdout.split()[-2:]])
    (default_port, default_segment), (port, segment) = sizes
    assert port > 2 * default_port, sizes
    assert default_segment < 1 << 20 and segment >= 4 << 20, sizes
