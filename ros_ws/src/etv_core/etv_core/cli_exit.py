"""Shared by the command-line entry points: a reader that closes the pipe ends them quietly."""

from __future__ import annotations

import functools
import os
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
