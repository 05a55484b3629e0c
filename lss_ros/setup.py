from setuptools import find_packages, setup

package_name = "lss_ros"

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
    description="What the simulator's nodes share: graph names and QoS, parameter declaration, node runtime",
    license="Apache-2.0",
)
