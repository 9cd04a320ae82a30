from setuptools import find_packages, setup

package_name = "tail_ilc_bags"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # colcon test: pytest over setup.cfg's testpaths
    zip_safe=True,
    maintainer="TAIL-ILC testbed developers",
    maintainer_email="tail-ilc@example.org",
    description="rosbag2-compatible MCAP bags of the TAIL-ILC testbed",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "record = tail_ilc_bags.recorder:main",
        "replay = tail_ilc_bags.replayer:main",
        "info = tail_ilc_bags.bag_info:main",
        "reindex = tail_ilc_bags.bag_reindex:main",
        "foxglove = tail_ilc_bags.foxglove_bridge:main",
    ]},
)
