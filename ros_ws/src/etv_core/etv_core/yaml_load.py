"""YAML loading with numbers read as numbers however they are written.

PyYAML follows YAML 1.1, whose float pattern needs a dot and a signed exponent:
``1e3`` and ``1.0e300`` come back as strings. :func:`load` is ``yaml.safe_load``
with the YAML 1.2 core schema's float pattern (``1e3``, ``1.0e300``, ``.5``,
``-2E-4``, ``.inf``, ``.nan``), so a parameter file means what it says.
"""

from __future__ import annotations

import re

import yaml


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
