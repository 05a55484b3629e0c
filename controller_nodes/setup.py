from setuptools import find_packages, setup

package_name = "controller_nodes"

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
    description="One controller node per substructure, and controller hosts that hold several",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "controller = controller_nodes.controller_node:main",
            "controller_host = controller_nodes.host:main",
        ]
    },
)
