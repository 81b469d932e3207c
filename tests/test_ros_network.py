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

from swarm_sim_node.spin import BackgroundNode
from ros_system import BEHAVIORS, running_nodes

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


PORT_SIZE_CHECK = textwrap.dedent("""
    import os, re, rclpy
    rclpy.init()
    node = rclpy.create_node('port_check')
    base = 7400 + 250 * int(os.environ['ROS_DOMAIN_ID'])
    maps = open(f'/proc/{os.getpid()}/maps').read().splitlines()
    ports = {line.split()[-1] for line in maps if re.search(r'/dev/shm/fastdds_port\\d+$', line)}
    own = [p for p in ports if base <= int(p.rsplit('port', 1)[1]) < base + 250]
    print(max(os.path.getsize(p) for p in own))
""")
"""Prints the size (bytes) of the largest shared-memory port of its domain that this participant maps."""


def test_the_localhost_profile_enlarges_the_shared_memory_port_queue(tmp_path):
    """Issue 10, item 7: a 512-message port overflowed within one tick at 100 robots; the profile's
    4,096 must reach FastDDS, judged by the size of the participant's own port segments. Each run gets
    a domain of its own outside the tests' 1-101 (discovery off), so no other participant made its ports."""
    from swarmgail.ros_env import LOCALHOST_PROFILE, write_localhost_profile

    default_queue = tmp_path / "default_queue.xml"
    default_queue.write_text(LOCALHOST_PROFILE.replace("<port_queue_capacity>4096</port_queue_capacity>", ""))
    assert default_queue.read_text() != LOCALHOST_PROFILE
    sizes = []
    for k, profile in enumerate((default_queue, write_localhost_profile(tmp_path / "profile.xml"))):
        domain = 102 + 2 * (int(os.environ["ROS_DOMAIN_ID"]) % 24) + k
        env = {**os.environ, "FASTDDS_DEFAULT_PROFILES_FILE": str(profile), "ROS_DOMAIN_ID": str(domain),
               "ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}
        done = subprocess.run([sys.executable, "-c", PORT_SIZE_CHECK], env=env, capture_output=True, text=True,
                              timeout=60)
        assert done.returncode == 0, done.stderr
        sizes.append(int(done.stdout.split()[-1]))
    assert sizes[1] > 2 * sizes[0], sizes
