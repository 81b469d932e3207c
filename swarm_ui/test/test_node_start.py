"""The browser-tool node started on a port another process holds: one clear error, the bad-config exit."""
import socket
import subprocess
import sys

import pytest

from swarm_interface.spin import EXIT_BAD_CONFIG

pytestmark = pytest.mark.ros


def test_a_taken_port_stops_the_node_with_one_error_naming_it():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        done = subprocess.run([sys.executable, "-m", "swarm_ui.node", "--ros-args", "-p", f"port:={port}"],
                              capture_output=True, text=True, timeout=60)
    out = done.stdout + done.stderr
    assert done.returncode == EXIT_BAD_CONFIG, out
    assert f"cannot serve the page on 127.0.0.1:{port}" in out and "in use" in out, out
    assert "Traceback" not in out, out
