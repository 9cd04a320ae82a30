from setuptools import find_packages, setup

package_name = "expert_dataset"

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
    description="The expert dataset: its format, its bags, its loader",
    license="Apache-2.0",
)
