from glob import glob

from setuptools import find_packages, setup

package_name = "tail_ilc_ff"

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
    description="TAIL-ILC, NN-ILC and mass feedforward",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "server = tail_ilc_ff.serving.server_node:main",
        "train = tail_ilc_ff.training.train_cli:main",
        "request = tail_ilc_ff.clients.request_cli:main",
        "adapt = tail_ilc_ff.clients.adapt_cli:main",
    ]},
)
