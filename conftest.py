"""Test session setup shared by every package: an isolated, localhost-only ROS 2 domain."""
import os
import random

# Tests that start nodes must not see other runs: own domain id, localhost-only discovery.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(1, 100)))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
