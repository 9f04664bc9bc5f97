"""Checks of the ROS params files a user hands a node (``--ros-args --params-file FILE``).

rcl parses these files in ``rclpy.init``; a missing file or bad YAML becomes a
long ``RCLError`` there, and an empty file is silently accepted (the node then
runs on its defaults). :func:`params_file_problem` checks each file first and
returns one line naming the file and the problem, or None.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from etv_core import yaml_load


def params_files(argv: list[str]) -> list[str]:
    """The ``--params-file`` arguments inside ``--ros-args`` sections of ``argv``."""
    out, in_ros, i = [], False, 0
    while i < len(argv):
        a = argv[i]
        if a == "--ros-args":
            in_ros = True
        elif a == "--":
            in_ros = False
        elif in_ros and a == "--params-file":
            if i + 1 >= len(argv):
                out.append("")
            else:
                out.append(argv[i + 1])
                i += 1
        i += 1
    return out


def check_params_file(path: str) -> str | None:
    """One line describing what is wrong with the params file ``path``, or None."""
    if not path:
        return "--params-file needs a file name"
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        return f"params file {path}: file not found"
    except IsADirectoryError:
        return f"params file {path}: is a directory"
    except (OSError, UnicodeDecodeError) as exc:
        return f"params file {path}: cannot read ({getattr(exc, 'strerror', None) or exc})"
    if not text.strip():
        return f"params file {path}: the file is empty"
    try:
        doc = yaml_load.load(text)
    except yaml.YAMLError as exc:
        return f"params file {path}: {yaml_load.describe(exc)}"
    if not isinstance(doc, dict) or not doc:
        return f"params file {path}: expected a mapping of node names to 'ros__parameters' sections"
    for node, section in doc.items():
        if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
            return f"params file {path}: node '{node}' has no 'ros__parameters' mapping"
    return None


def params_file_problem(argv: list[str]) -> str | None:
    """The first problem of any params file named in ``argv``, or None."""
    for path in params_files(argv):
        problem = check_params_file(path)
        if problem:
            return problem
    return None
