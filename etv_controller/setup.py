"""colcon (ament_python) build of the etv_controller package; pip users install the root pyproject."""
from setuptools import setup

PACKAGE = "etv_controller"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=[PACKAGE],
    package_data={PACKAGE: []},
    data_files=[("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
                ("share/" + PACKAGE, ["package.xml"])],
    install_requires=["setuptools"],
    zip_safe=True,
    entry_points={"console_scripts": ["etv-controller = etv_controller.node:main"]},
)
