"""Shared by the command-line entry points: a reader that closes the pipe ends them quietly,
and Ctrl-C while they still import (rclpy, numpy: about a second) ends them without a
traceback."""

from __future__ import annotations

import functools
import importlib
import os
import signal
import sys
from collections.abc import Callable

BROKEN_PIPE = 128 + 13
"""Exit code when stdout's reader went away (``| head``): the shell's code for SIGPIPE."""


def quiet_on_closed_pipe(main: Callable[..., int]) -> Callable[..., int]:
    """Wrap a ``main()``: output cut short by a closed pipe is no error worth a traceback.

    stdout is flushed inside the guard, then pointed at /dev/null so the interpreter's
    own flush at exit cannot raise again (the recipe of Python's ``signal`` docs)."""

    @functools.wraps(main)
    def guarded(*args, **kwargs) -> int:
        try:
            code = main(*args, **kwargs)
            sys.stdout.flush()
            return code
        except BrokenPipeError:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return BROKEN_PIPE

    return guarded


INTERRUPTED = 128 + 2
"""Exit code of a command stopped by Ctrl-C (SIGINT)."""


def lazy_main(target: str) -> Callable[..., int]:
    """The console script's ``main`` for ``"module:function"``: the module is imported when the
    command runs, inside the guard, so Ctrl-C during the import exits 130 quietly (a console
    script importing the module itself shows the import's traceback)."""

    def main(*args, **kwargs) -> int:
        module, _, name = target.partition(":")
        # OpenBLAS reads its thread count when numpy loads, which the import below does: the
        # loop's 2x2 to 6x6 matrices only pay for its threads' hand-offs (a 6x6 expm took 10-24
        # ms under load instead of 0.03 ms), and one thread gives the same bits
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        try:
            run = getattr(importlib.import_module(module), name)
        except KeyboardInterrupt:
            return INTERRUPTED
        return run(*args, **kwargs)

    main.__doc__ = f"Run ``{target}``, imported on the call."
    return main


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def stop_on_sigterm() -> None:
    """SIGTERM stops the command as Ctrl-C does (its KeyboardInterrupt handling runs)."""
    signal.signal(signal.SIGTERM, _interrupt)
