"""colcon (ament_python) build of the etv_reference package; pip users install the root pyproject."""
from setuptools import setup

PACKAGE = "etv_reference"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=[PACKAGE],
    package_data={PACKAGE: []},
    data_files=[("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
                ("share/" + PACKAGE, ["package.xml"])],
    install_requires=["setuptools"],
    zip_safe=True,
    entry_points={"console_scripts": ["etv-reference = etv_reference.node:main"]},
)
