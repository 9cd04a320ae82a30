from glob import glob

from setuptools import find_packages, setup

package_name = "ilc_expert"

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
    description="Frequency-domain ILC expert and the builder of the expert dataset",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "expert = ilc_expert.expert_node:main",
        "build_dataset = ilc_expert.build_dataset:main",
        "convergence = ilc_expert.convergence_report:main",
    ]},
)
