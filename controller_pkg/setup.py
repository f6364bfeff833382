"""ament_python package of the QP controller library and its nodes."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "controller_pkg"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Adaptive-gains controls team",
    maintainer_email="controls@adaptive-gains.org",
    description="Closed-loop QP controller with adaptive-gain constraints.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "constraint_talker = controller_pkg.ros.constraint_talker:main",
            "constraint_listener = controller_pkg.ros.constraint_listener:main",
            "qp_controller = controller_pkg.ros.qp_controller:main",
            "run_scenario = controller_pkg.ros.scenario_runner:main",
            "mcap_recorder = controller_pkg.ros.mcap_recorder:main",
            "bag_replay = controller_pkg.ros.bag_replay:main",
            "mcap_recover = controller_pkg.recording.recover:main",
            "analyze = controller_pkg.analysis.analyze:main",
            "run_campaign = controller_pkg.campaign.run_campaign:main",
        ],
    },
)
