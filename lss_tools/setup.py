from setuptools import find_packages, setup

package_name = "lss_tools"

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
        "matplotlib",
        "mcap",
        "rosbags",
        "dask",
        "distributed",
        "pyarrow",
    ],
    zip_safe=True,
    maintainer="lss maintainers",
    maintainer_email="maintainers@users.noreply.lss.example",
    description="The lss command line, the YAML launch runner, bag tools and the paper's figures",
    license="Apache-2.0",
    entry_points={"console_scripts": ["lss = lss_cli.main:main"]},
)
