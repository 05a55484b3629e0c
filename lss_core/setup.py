from setuptools import find_packages, setup

package_name = "lss_core"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=[
        "setuptools",
        "numpy",
        "scipy",
        "pyyaml",
        "pydantic",
        "mcap",
        "zstandard",
        "lz4",
        "threadpoolctl",
    ],
    # python-control for lss_core.linear.export.to_control (a StateSpace with named signals).
    extras_require={"control": ["control>=0.10"]},
    zip_safe=True,
    maintainer="lss maintainers",
    maintainer_email="maintainers@users.noreply.lss.example",
    description="ROS-free library: MDMA dynamics, substructure database, plans, control laws; the rosbag2 MCAP format",
    license="Apache-2.0",
)
