from setuptools import find_packages, setup

package_name = "sim_node"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy"],
    zip_safe=True,
    maintainer="lss maintainers",
    maintainer_email="maintainers@users.noreply.lss.example",
    description="Plant, assembly-manager and recorder nodes: thin ROS 2 shells over lss_core",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "plant = sim_node.plant_node:main",
            "assembly_manager = sim_node.assembly_manager_node:main",
            "container = sim_node.container:main",
            "recorder = sim_node.recorder_node:main",
        ],
    },
)
