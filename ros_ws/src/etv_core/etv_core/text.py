"""Docstrings as terminal text: the reST markup of ``--help`` pages removed."""

from __future__ import annotations

import re

_ROLE = re.compile(r":(?:mod|func|class|meth|data|attr|obj):`~?([^`]+)`")


def plain(doc: str | None) -> str:
    """``:mod:`x```, ``:func:`f``` and ````code```` as ``x``, ``f()`` and ``code``."""
    if not doc:
        return ""

    def role(m: re.Match) -> str:
        name = m.group(1)
        return name + "()" if m.group(0).startswith(":func:") else name

    text = _ROLE.sub(role, doc)
    return text.replace("``", "")
