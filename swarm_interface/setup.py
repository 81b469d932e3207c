"""ament_python package that also installs with `pip install -e`."""
from setuptools import find_packages, setup

PACKAGE = "swarm_interface"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["numpy"],
    zip_safe=True,
    maintainer="SwarmGAIL developers",
    maintainer_email="swarmgail@example.org",
    description=open("package.xml").read().split("<description>")[1].split("</description>")[0],
    license="MIT",
    tests_require=["pytest"],
)
