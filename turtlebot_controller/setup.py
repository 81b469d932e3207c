"""ament_python package that also installs with `pip install -e`."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "turtlebot_controller"
ARENAS = sorted(glob("../ros2_ws/config/arenas/*.json"))
"""The shipped arenas, installed as share/turtlebot_controller/arenas/<name>.json (``shared_files.arena_path``)."""
if not ARENAS:
    raise SystemExit("no arenas in ../ros2_ws/config/arenas: build turtlebot_controller inside the repository checkout")

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/arenas", ARENAS),
    ],
    install_requires=["numpy", "swarm_interface", "swarm_robot"],
    zip_safe=True,
    maintainer="SwarmGAIL developers",
    maintainer_email="swarmgail@example.org",
    description=open("package.xml").read().split("<description>")[1].split("</description>")[0],
    license="MIT",
    tests_require=["pytest"],
    entry_points={"console_scripts": [f"{PACKAGE} = {PACKAGE}.node:main", f"pose_relay = {PACKAGE}.pose_relay:main"]},
)
