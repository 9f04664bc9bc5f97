"""Node entry points as a ROS user meets them: --help, and gains from --params-file."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import finish

from etv_core.errors import ParameterError
from etv_core.gains_format import load_gains
from etv_design.synthesis import loop_gains

BIN = Path(sys.executable).parent


@pytest.mark.parametrize("entry", ["etv-plant", "etv-controller", "etv-observer", "etv-reference"])
def test_node_help_is_plain_text_with_defaults_and_ranges(entry):
    out = subprocess.run([str(BIN / entry), "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "``" not in out.stdout and ":mod:" not in out.stdout and ":func:" not in out.stdout
    assert "Traceback" not in out.stderr
    if entry == "etv-reference":  # its own help: every option with its default and unit
        assert "(default 1.5707963267948966)" in out.stdout
    else:
        assert "1000.0 in [1, 10000], read-only: loop rate [Hz]" in out.stdout


def _scaled_gains_file(tmp_path) -> Path:
    """A gains file whose K differs from what a start-up design would give."""
    from etv_core.gains_format import save_gains

    path = save_gains(tmp_path / "gains.yaml", loop_gains("dv-e5"))
    doc = yaml.safe_load(path.read_text())
    pdc = doc["/**"]["ros__parameters"]["pdc"]
    pdc["K"] = [1.25 * v for v in pdc["K"]]
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize("which", ["controller", "observer"])
def test_params_file_gains_are_used_not_redesigned(tmp_path, domain_id, which):
    import rclpy
    from rclpy.context import Context

    from etv_controller.node import ControllerNode
    from etv_observer.node import ObserverNode

    path = _scaled_gains_file(tmp_path)
    want = load_gains(path)
    ctx = Context()
    rclpy.init(
        args=["x", "--ros-args", "--params-file", str(path)], context=ctx, domain_id=domain_id
    )
    node = None
    try:
        cls = ControllerNode if which == "controller" else ObserverNode
        node = cls(context=ctx)
        core = node.controller if which == "controller" else node.observer.core
        np.testing.assert_array_equal(core.gains.K, want.K)
        assert not np.allclose(core.gains.K, loop_gains("dv-e5").K)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_gains_given_twice_is_refused(tmp_path, domain_id):
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from etv_controller.node import ControllerNode

    path = _scaled_gains_file(tmp_path)
    ctx = Context()
    rclpy.init(
        args=["x", "--ros-args", "--params-file", str(path)], context=ctx, domain_id=domain_id
    )
    try:
        with pytest.raises(ParameterError, match="gains given twice"):
            ControllerNode(
                context=ctx, parameter_overrides=[Parameter("gains_file", value=str(path))]
            )
    finally:
        rclpy.try_shutdown(context=ctx)


def test_ctrl_c_during_start_up_prints_no_traceback(domain_id):
    """SIGINT while the node's module imports numpy and rclpy (about a second): sent once
    the process has mapped numpy's or rclpy's extension, so inside the guarded import and
    not in CPython's own start-up (site, the console script's first line), which no code
    of ours runs in (a fixed 50 ms landed there on a machine at load 7)."""
    import os
    import signal
    import time

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    proc = subprocess.Popen(
        [str(Path(sys.executable).parent / "etv-plant")],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    maps, deadline = Path(f"/proc/{proc.pid}/maps"), time.monotonic() + 60.0
    while proc.poll() is None and time.monotonic() < deadline:
        try:
            text = maps.read_text()
        except OSError:
            break
        if "_multiarray_umath" in text or "rclpy" in text:
            break
        time.sleep(0.001)
    proc.send_signal(signal.SIGINT)
    _, err = finish(proc, 60)
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert proc.returncode in (0, 130)  # 130 while importing, 0 once the node spun
