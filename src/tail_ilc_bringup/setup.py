from glob import glob

from setuptools import find_packages, setup

package_name = "tail_ilc_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config",
         glob("config/*.yaml") + glob("config/*.xml") + glob("config/*.json")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.xml")
         + glob("launch/*.launch.yaml")),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # colcon test: pytest over setup.cfg's testpaths
    zip_safe=True,
    maintainer="TAIL-ILC testbed developers",
    maintainer_email="tail-ilc@example.org",
    description="The end-to-end study of the TAIL-ILC testbed, its launch files and configuration",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "demo = tail_ilc_bringup.demo:main",
        "lab_day = tail_ilc_bringup.lab_day_cli:main",
    ]},
)
