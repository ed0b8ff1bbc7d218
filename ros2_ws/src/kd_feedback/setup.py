from setuptools import find_packages, setup

package_name = "kd_feedback"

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
    description="Feedback gain design and 1 kHz hierarchical inverse dynamics of the kd stack",
    license="BSD-3-Clause",
    entry_points={"console_scripts": ["feedback = kd_feedback.node:main"]},
)
