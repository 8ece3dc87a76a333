"""ament_python package roller_twin (the interface package is msg_defs/, roller_twin_msgs)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "roller_twin"

# executables: `ros2 run roller_twin <name>` (lib/roller_twin/<name>) and the venv's bin/
EXECUTABLES = {
    "simulator": "roller_twin.nodes.simulator:main",
    "estimator": "roller_twin.nodes.estimator:main",
    "controller": "roller_twin.nodes.controller:main",
    "twin": "roller_twin.nodes.twin:main",
    "recorder": "roller_twin.cli.record:node_main",
    "play": "roller_twin.cli.play:node_main",
    "roller-twin": "roller_twin.cli.main:main",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
        ("share/" + PACKAGE + "/config/scenarios", glob("config/scenarios/*.yaml")),
        ("share/" + PACKAGE + "/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="roller_twin developers",
    maintainer_email="roller-twin@example.org",
    description="Digital twin of a vibratory roller compactor for ROS 2",
    license="Apache-2.0",
    python_requires=">=3.11,<3.14",
    entry_points={"console_scripts": [f"{k} = {v}" for k, v in EXECUTABLES.items()]},
)
