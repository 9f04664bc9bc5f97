"""colcon (ament_python) build of the etv_plant package; pip users install the root pyproject."""
from setuptools import setup

PACKAGE = "etv_plant"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=[PACKAGE],
    package_data={PACKAGE: ["params/*.yaml"]},
    data_files=[("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
                ("share/" + PACKAGE, ["package.xml"])],
    install_requires=["setuptools"],
    zip_safe=True,
    entry_points={"console_scripts": ["etv-plant = etv_plant.node:main"]},
)
