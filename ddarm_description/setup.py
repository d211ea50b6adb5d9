from glob import glob

from setuptools import find_packages, setup

PACKAGE = "ddarm_description"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/urdf", glob("urdf/*.urdf")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="DDArm developers",
    maintainer_email="ddarm-dev@example.com",
    description="The CMU Direct-Drive Arm's data, URDF and ROS-free loaders.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "generate_urdf = ddarm_description.urdf_generator:main",
        ]
    },
)
