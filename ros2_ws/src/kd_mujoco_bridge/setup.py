from setuptools import find_packages, setup

package_name = "kd_mujoco_bridge"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={"": ["**/*.yaml"]},
    include_package_data=True,
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="MuJoCo simulation bridge of the kd stack",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "mujoco_bridge = kd_mujoco_bridge.node:main",
            "posture_hold = kd_mujoco_bridge.hold_node:main",
        ]
    },
)
