"""The package graph of the workspace, read from the code's imports.

Used by ``tests/test_package_graph.py`` (package.xml must equal the imports, no
cycles) and by hand: ``python tools/package_graph.py`` prints each package's
dependencies, layer by layer.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path
from xml.etree import ElementTree

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = {  # name -> folder holding package.xml
    **{
        p: ROOT / "ros_ws" / "src" / p
        for p in ("etv_core", "etv_design", "etv_ros", "etv_bag", "etv_bringup")
    },
    **{p: ROOT / p for p in ("etv_plant", "etv_reference", "etv_observer", "etv_controller")},
}
ROSDEP = {  # imported top-level module -> rosdep key
    "rclpy": "rclpy",
    "rcl_interfaces": "rcl_interfaces",
    "std_msgs": "std_msgs",
    "diagnostic_msgs": "diagnostic_msgs",
    "rosgraph_msgs": "rosgraph_msgs",
    "builtin_interfaces": "builtin_interfaces",
    "sensor_msgs": "sensor_msgs",
    "domain_coordinator": "domain_coordinator",
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "cvxpy": "python3-cvxpy",
    "matplotlib": "python3-matplotlib",
    "mcap": "python3-mcap",
    "mcap_ros2": "python3-mcap-ros2-support",
    "rosbags": "python3-rosbags",
    "pytest": "python3-pytest",
    "foxglove": "python3-foxglove-sdk",
    "dask": "python3-dask",
    "distributed": "python3-distributed",
    "websockets": "python3-websockets",
    "pandas": "python3-pandas",
}


def imports_of(files) -> set[str]:
    """Top-level modules imported anywhere in ``files`` (function-level imports included)."""
    found = set()
    for f in files:
        for node in ast.walk(ast.parse(Path(f).read_text(), str(f))):
            if isinstance(node, ast.Import):
                found |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    return found


def dependency_keys(modules: set[str], own: str) -> set[str]:
    """rosdep keys / package names for imported ``modules``; unknown third parties raise."""
    keys = set()
    for m in modules - set(sys.stdlib_module_names) - {own, "__future__"}:
        if m in PACKAGES:
            keys.add(m)
        elif m in ROSDEP:
            keys.add(ROSDEP[m])
        else:
            raise KeyError(
                f"{own}: imports {m!r}, which has no rosdep key in tools/package_graph.py"
            )
    return keys


def code_dependencies(name: str) -> tuple[set[str], set[str]]:
    """(run-time, test-only) dependencies of package ``name`` from its imports."""
    folder = PACKAGES[name]
    run = dependency_keys(imports_of((folder / name).rglob("*.py")), name)
    test_files = list((folder / "test").rglob("*.py"))
    local = {f.stem for f in test_files}  # helpers beside the tests
    test = dependency_keys(imports_of(test_files) - local, name) - run
    return run, test


def declared(name: str) -> tuple[set[str], set[str]]:
    """(exec_depend, test_depend) of package ``name``'s package.xml."""
    tree = ElementTree.parse(PACKAGES[name] / "package.xml")
    return (
        {str(e.text) for e in tree.iterfind("exec_depend")},
        {str(e.text) for e in tree.iterfind("test_depend")},
    )


def layers() -> list[list[str]]:
    """Packages in topological layers (each depends only on earlier layers); raises on a cycle."""
    deps = {p: code_dependencies(p)[0] & set(PACKAGES) for p in PACKAGES}
    done: list[str] = []
    out = []
    while len(done) < len(deps):
        layer = sorted(p for p, d in deps.items() if p not in done and d <= set(done))
        if not layer:
            rest = {p: sorted(d - set(done)) for p, d in deps.items() if p not in done}
            raise ValueError(f"dependency cycle among {rest}")
        out.append(layer)
        done += layer
    return out


if __name__ == "__main__":
    for i, layer in enumerate(layers()):
        for p in layer:
            run, test = code_dependencies(p)
            print(
                f"layer {i}  {p:15} -> {', '.join(sorted(run))}"
                + (f"   (test: {', '.join(sorted(test))})" if test else "")
            )
