"""colcon (ament_python) build of etv_bringup; pip users install the root pyproject instead."""

from pathlib import Path

from setuptools import setup

PACKAGE = "etv_bringup"
DATA = [
    "scenarios",
    "layouts",
    "sweeps",
]  # folders inside the package, also installed under share/etv_bringup/

here = Path(__file__).parent
data_files = [
    ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
    ("share/" + PACKAGE, ["package.xml"]),
]
for folder in DATA:
    files = sorted(
        str(p.relative_to(here)) for p in (here / PACKAGE / folder).glob("*") if p.is_file()
    )
    data_files.append((f"share/{PACKAGE}/{folder}", files))

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=[PACKAGE],
    package_data={PACKAGE: [f"{folder}/*" for folder in DATA]},
    data_files=data_files,
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},
    zip_safe=False,
    entry_points={
        "console_scripts": [
            "etv-bag = etv_bringup:bag_main",
            "etv-identify = etv_bringup:identify_main",
            "etv-run = etv_bringup:run_main",
            "etv-demo = etv_bringup:demo_main",
            "etv-report = etv_bringup:report_main",
            "etv-sweep = etv_bringup:sweep_main",
        ]
    },
)
