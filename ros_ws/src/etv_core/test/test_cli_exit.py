"""A command whose stdout reader goes away (``| head``) exits quietly with 141."""

from __future__ import annotations

import os
import subprocess
import sys

from etv_core.cli_exit import BROKEN_PIPE

SCRIPT = """
import sys
from etv_core.cli_exit import quiet_on_closed_pipe

@quiet_on_closed_pipe
def main():
    for k in range(200000):
        print("line", k)
    return 0

sys.exit(main())
"""


def test_closed_pipe_ends_the_command_without_a_traceback():
    proc = subprocess.Popen(
        [sys.executable, "-c", SCRIPT], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert proc.stdout.readline() == b"line 0\n"
    proc.stdout.close()  # as head does after its lines
    err = proc.stderr.read().decode()
    assert proc.wait() == BROKEN_PIPE
    assert err == ""


def test_a_complete_run_keeps_its_exit_code():
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT.replace("200000", "3").replace("return 0", "return 5")],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 5 and out.stdout.count("line") == 3 and out.stderr == ""


def test_ctrl_c_while_the_command_imports_exits_130(tmp_path, monkeypatch):
    from etv_core.cli_exit import INTERRUPTED, lazy_main

    (tmp_path / "slow_to_import.py").write_text("raise KeyboardInterrupt\n")
    (tmp_path / "fine.py").write_text("def main(argv=None):\n    return len(argv)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert lazy_main("slow_to_import:main")() == INTERRUPTED == 130
    assert lazy_main("fine:main")(["a", "b"]) == 2  # arguments and exit code pass through


def test_a_command_loads_numpy_with_one_blas_thread_unless_told():
    """The console scripts' import runs with ``OPENBLAS_NUM_THREADS=1`` by default, a value
    the user set is kept."""
    script = (
        "import os, sys\n"
        "from etv_core.cli_exit import lazy_main\n"
        "lazy_main('os.path:join')('a')\n"
        "print(os.environ['OPENBLAS_NUM_THREADS'])\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    run = [sys.executable, "-c", script]
    assert subprocess.run(run, env=env, capture_output=True, text=True).stdout == "1\n"
    env["OPENBLAS_NUM_THREADS"] = "3"
    assert subprocess.run(run, env=env, capture_output=True, text=True).stdout == "3\n"
