"""colcon (ament_python) build of the ros_ws package; pip users install the root pyproject."""
from setuptools import setup

PACKAGE = "ros_ws"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=[PACKAGE],
    package_data={PACKAGE: ["scenarios/*.yaml"]},
    data_files=[("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
                ("share/" + PACKAGE, ["package.xml"])],
    install_requires=["setuptools"],
    zip_safe=True,
    entry_points={"console_scripts": ["etv-design = ros_ws.design_cli:main", "etv-record = ros_ws.recorder_node:main", "etv-bag = ros_ws.bag_cli:main", "etv-run = ros_ws.run:main", "etv-demo = ros_ws.demo:main", "etv-report = ros_ws.report:main"]},
)
