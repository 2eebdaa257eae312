from glob import glob

from setuptools import find_packages, setup

PACKAGE = "swarm_world"

CONSOLE_SCRIPTS = [
    "world = swarm_world.world_node:main",
    "ideal_world = swarm_world.ideal_world_node:main",
]

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Swarm Project",
    maintainer_email="swarm@example.com",
    description="Simulated world of the swarm",
    license="MIT",
    entry_points={"console_scripts": CONSOLE_SCRIPTS},
)
