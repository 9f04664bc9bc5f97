"""YAML loading with numbers read as numbers however they are written.

PyYAML follows YAML 1.1, whose float pattern needs a dot and a signed exponent:
``1e3`` and ``1.0e300`` come back as strings. :func:`load` is ``yaml.safe_load``
with the YAML 1.2 core schema's float pattern (``1e3``, ``1.0e300``, ``.5``,
``-2E-4``, ``.inf``, ``.nan``), so a parameter file means what it says.
:func:`load_file` reads a file with it and :func:`shipped` finds a shipped file by
name, both with one-line :class:`~etv_core.errors.ParameterError` messages.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable
from pathlib import Path

import yaml

from etv_core.errors import ParameterError


class NumberLoader(yaml.SafeLoader):
    """SafeLoader whose floats follow the YAML 1.2 core schema."""


_FLOAT = re.compile(
    r"""^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
NumberLoader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:float"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
NumberLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))


def load(text: str):
    """``yaml.safe_load`` with YAML 1.2 numbers (integers stay integers)."""
    return yaml.load(text, Loader=NumberLoader)


def describe(exc: yaml.YAMLError) -> str:
    """A YAML parse error in one line: where and what."""
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    return f"invalid YAML{where} (truncated file?): {problem}"


def load_file(path: Path):
    """The document of the YAML file ``path`` (:func:`load`); ParameterError naming the
    file when it cannot be read or parsed."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ParameterError(f"{path}: not a text file") from None
    try:
        return load(text)
    except yaml.YAMLError as exc:
        raise ParameterError(f"{path}: {describe(exc)}") from None


def shipped(name_or_path: str | Path, folder: Path, what: str, known: Callable[[], Iterable[str]]):
    """The file ``name_or_path`` names: a path as given, a bare name (no suffix, and no
    such file here) the shipped ``folder/NAME.yaml``; ParameterError listing ``known()``
    when no such ``what`` is shipped."""
    path = Path(name_or_path)
    if path.suffix or path.is_file():
        return path
    path = folder / f"{name_or_path}.yaml"
    if not path.exists():
        raise ParameterError(f"unknown {what} {str(name_or_path)!r}; known: {', '.join(known())}")
    return path
