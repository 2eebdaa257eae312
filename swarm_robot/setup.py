from glob import glob

from setuptools import find_packages, setup

PACKAGE = "swarm_robot"

CONSOLE_SCRIPTS = [
    "robots = swarm_robot.robots_node:main",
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
    description="Robot controllers of the distributed cohesive swarm (Krupke et al., IROS 2015)",
    license="MIT",
    entry_points={"console_scripts": CONSOLE_SCRIPTS},
)
