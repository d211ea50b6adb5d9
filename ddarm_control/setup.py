from glob import glob

from setuptools import find_packages, setup

PACKAGE = "ddarm_control"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/scenarios", glob("scenarios/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="DDArm developers",
    maintainer_email="ddarm-dev@example.com",
    description="The DDArm controllers: per-joint servo law, gain design, speed-limit brake, phase-lag compensator, feedforward, trajectories (sections 5-7).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "servo = ddarm_control.nodes.entry:servo",
            "servos = ddarm_control.nodes.entry:servos",
            "feedforward = ddarm_control.nodes.entry:feedforward",
            "trajectory = ddarm_control.nodes.entry:trajectory",
            "example_controller = ddarm_control.examples.pd_controller:main",
            "controller = ddarm_control.nodes.entry:controller",
        ]
    },
)
