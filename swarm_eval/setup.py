from glob import glob

from setuptools import find_packages, setup

PACKAGE = "swarm_eval"

CONSOLE_SCRIPTS = [
    "swarm-sim = swarm_eval.experiments.sim:main",
    "swarm-sweep = swarm_eval.experiments.sweep:main",
    "swarm-figure = swarm_eval.experiments.figures:main",
    "evaluator = swarm_eval.ros.evaluator_node:main",
    "recorder = swarm_eval.bags.recorder_node:main",
    "swarm-render = swarm_eval.pictures.cli:main",
    "swarm-bag-recover = swarm_eval.bags.bag:main",
    "swarm-launch = swarm_eval.ros.launch:main",
]

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
        ("share/" + PACKAGE + "/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Swarm Project",
    maintainer_email="swarm@example.com",
    description="Evaluation of swarm runs",
    license="MIT",
    entry_points={"console_scripts": CONSOLE_SCRIPTS},
)
