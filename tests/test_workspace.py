"""The package graph and the colcon workspace a ROS user builds in ``ros_ws/``.

package.xml must declare exactly what the code imports, the packages must form
layers without cycles, and ``colcon build`` / ``colcon test`` must work from PyPI's
colcon, with params and scenarios installed under ``share/<pkg>/``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
import package_graph as graph  # noqa: E402

NODE_PACKAGES = ("etv_plant", "etv_reference", "etv_observer", "etv_controller")
COLCON = Path(sys.executable).with_name("colcon")


@pytest.mark.parametrize("name", sorted(graph.PACKAGES))
def test_package_xml_declares_what_the_code_imports(name):
    run, test = graph.code_dependencies(name)
    exec_declared, test_declared = graph.declared(name)
    assert exec_declared == run, (
        f"{name}/package.xml exec_depend: undeclared {sorted(run - exec_declared)}, "
        f"unused {sorted(exec_declared - run)}"
    )
    assert test <= test_declared, f"{name}: undeclared test_depend {sorted(test - test_declared)}"


def test_layers_have_no_cycles_and_keep_their_roles():
    layers = graph.layers()
    assert layers[0] == ["etv_core"]
    assert layers[-1] == ["etv_bringup"]
    for name in ("etv_core", "etv_design"):
        run, _ = graph.code_dependencies(name)
        assert "rclpy" not in run, f"{name} must stay ROS-free"
    for name in NODE_PACKAGES:
        run, _ = graph.code_dependencies(name)
        assert not (run & set(NODE_PACKAGES)), f"{name} imports another node package"


def test_a_cycle_is_reported(monkeypatch):
    deps = {"a": ({"b"}, set()), "b": ({"a"}, set())}
    monkeypatch.setattr(graph, "PACKAGES", {"a": None, "b": None})
    monkeypatch.setattr(graph, "code_dependencies", lambda name: deps[name])
    with pytest.raises(ValueError, match="cycle"):
        graph.layers()


def _colcon(*args, cwd, tmp):
    env = {**os.environ, "COLCON_HOME": str(tmp / "colcon_home")}
    return subprocess.run(
        [str(COLCON), "--log-base", str(tmp / "log"), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_colcon_lists_the_layers_in_topological_order(tmp_path):
    out = _colcon("list", "--topological-order", "--names-only", cwd=ROOT / "ros_ws", tmp=tmp_path)
    assert out.returncode == 0, out.stderr
    order = out.stdout.split()
    assert sorted(order) == sorted(graph.PACKAGES)
    for layer_index, layer in enumerate(graph.layers()):
        for later in graph.layers()[layer_index + 1 :]:
            for p in layer:
                for q in later:
                    assert order.index(p) < order.index(q), f"{p} must come before {q}"


def test_colcon_build_install_space_runs_and_colcon_test_finds_tests(tmp_path):
    base = ["--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install")]
    out = _colcon("build", *base, cwd=ROOT / "ros_ws", tmp=tmp_path)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    install = tmp_path / "install"
    pyver = f"python{sys.version_info.major}.{sys.version_info.minor}"
    for pkg, data in (
        ("etv_core", "params/dv-e5.yaml"),
        ("etv_bringup", "scenarios/paper.yaml"),
        ("etv_design", "gains/dv-e5.yaml"),
    ):
        assert (install / pkg / "share" / pkg / data).is_file(), f"share/{pkg}/{data} missing"
    sites = [str(install / p / "lib" / pyver / "site-packages") for p in graph.PACKAGES]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sites)}
    where = subprocess.run(
        [sys.executable, "-c", "import etv_core.parameters as p; print(p.__file__)"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert where.returncode == 0, where.stderr
    assert where.stdout.strip().startswith(str(install)), "imported from outside the install space"
    script = install / "etv_design" / "lib" / "etv_design" / "etv-design"
    run = subprocess.run(
        [sys.executable, str(script), "--params", "dv-e5", "--out", str(tmp_path / "g.yaml")],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert (tmp_path / "g.yaml").is_file()
    ws = ROOT / "ros_ws"
    test = _colcon("test", *base, "--packages-select", "etv_core", cwd=ws, tmp=tmp_path)
    assert test.returncode == 0, test.stdout[-2000:] + test.stderr[-2000:]
    report = (tmp_path / "build" / "etv_core" / "pytest.xml").read_text()
    assert 'errors="0"' in report and 'failures="0"' in report and 'tests="0"' not in report


def test_colcon_symlink_install_builds(tmp_path):
    out = _colcon(
        "build",
        "--symlink-install",
        "--build-base",
        str(tmp_path / "build"),
        "--install-base",
        str(tmp_path / "install"),
        "--packages-up-to",
        "etv_plant",
        cwd=ROOT / "ros_ws",
        tmp=tmp_path,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    params = tmp_path / "install" / "etv_core" / "share" / "etv_core" / "params" / "dv-e5.yaml"
    assert params.is_file() and params.is_symlink()
