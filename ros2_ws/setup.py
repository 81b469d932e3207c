"""The `swarmgail` orchestrator and command-line interface."""
from setuptools import find_packages, setup

setup(
    name="swarmgail",
    version="0.1.0",
    packages=find_packages(include=["swarmgail", "swarmgail.*"]),
    install_requires=["numpy", "pyyaml", "swarm_interface", "swarm_robot", "swarm_sim_node", "swarm_behaviors",
                      "feature_aggregator", "swarm_bags", "turtlebot_controller", "gail_trainer", "swarm_ui"],
    entry_points={"console_scripts": ["swarmgail = swarmgail.cli:main"]},
)
