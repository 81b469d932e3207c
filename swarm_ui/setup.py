"""ament_python package that also installs with `pip install -e`."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "swarm_ui"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["static/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/static", glob("swarm_ui/static/*")),
    ],
    install_requires=["numpy", "aiohttp", "swarm_interface", "swarm_robot", "swarm_behaviors", "feature_aggregator",
                      "swarm_bags"],
    zip_safe=False,
    maintainer="SwarmGAIL developers",
    maintainer_email="swarmgail@example.org",
    description=open("package.xml").read().split("<description>")[1].split("</description>")[0],
    license="MIT",
    tests_require=["pytest"],
    entry_points={"console_scripts": [f"{PACKAGE} = {PACKAGE}.node:main"]},
)
