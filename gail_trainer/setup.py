"""ament_python package that also installs with `pip install -e`."""
from setuptools import find_packages, setup

PACKAGE = "gail_trainer"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["numpy", "scipy", "torch", "gymnasium", "stable-baselines3", "imitation", "matplotlib", "tqdm",
                      "ray", "swarm_interface", "swarm_robot", "swarm_sim_node", "swarm_behaviors",
                      "feature_aggregator", "swarm_bags", "turtlebot_controller"],
    zip_safe=True,
    maintainer="SwarmGAIL developers",
    maintainer_email="swarmgail@example.org",
    description=open("package.xml").read().split("<description>")[1].split("</description>")[0],
    license="MIT",
    tests_require=["pytest"],
    entry_points={"console_scripts": [f"{PACKAGE} = {PACKAGE}.ros_node:main"]},
)
