from glob import glob

from setuptools import find_packages, setup

package_name = "mmpa_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # colcon test: pytest over setup.cfg's testpaths
    zip_safe=True,
    maintainer="TAIL-ILC testbed developers",
    maintainer_email="tail-ilc@example.org",
    description="The MMPA sim node over mmpa_model; Bode and error-budget tools",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "sim = mmpa_sim.sim_node:main",
        "bode = mmpa_sim.bode:main",
        "budget = mmpa_sim.error_budget:main",
    ]},
)
