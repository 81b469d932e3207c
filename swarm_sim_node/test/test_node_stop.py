"""``run_node``: a stop request ends the node cleanly, and a teardown that hangs is cut off at the deadline."""
import signal
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.ros

NODE = textwrap.dedent("""
    import sys, time
    from rclpy.node import Node
    from swarm_interface.spin import run_node

    class Stuck(Node):
        def __init__(self, name):
            super().__init__(name)
            self._started = self.create_timer(0.01, self._spinning)

        def _spinning(self):
            self.destroy_timer(self._started)
            print("spinning", flush=True)

        def destroy_node(self):
            if {hang}:
                time.sleep(60)
            return super().destroy_node()

    sys.exit(run_node(lambda: Stuck("stuck_teardown"), name="stuck_teardown"))
""")


def stop_node(hang: bool) -> tuple[int, str]:
    proc = subprocess.Popen([sys.executable, "-c", NODE.format(hang=hang)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        assert proc.stdout.readline().strip() == "spinning"  # printed from inside the spin
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, out


def test_a_stop_request_ends_the_node_with_status_0():
    code, out = stop_node(hang=False)
    assert code == 0 and "still stopping" not in out, out


def test_a_hanging_teardown_is_reported_with_its_stack_and_cut_off():
    code, out = stop_node(hang=True)
    assert code == 0, out
    assert "[stuck_teardown] still stopping 4 s after the stop request" in out
    assert "in destroy_node" in out and "exiting without finishing the teardown" in out
