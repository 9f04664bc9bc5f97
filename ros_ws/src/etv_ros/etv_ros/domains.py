"""Runs that cannot cross: reserve a free domain id, and look for foreign publishers.

* :func:`reserve_domain` takes a domain id the way launch_testing does, through
  ``domain_coordinator`` (a domain is taken while a socket is bound to port
  32768 + id on this host), from a given range; the reservation lasts until
  :meth:`Reservation.release`.
* :func:`foreign_publishers` names every publisher on a contract topic beyond the
  ones this run owns (one per topic it produces): another run, or a tool publishing
  into this one.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

from etv_core import contract
from etv_ros.authority import publisher_name

COORDINATED = range(1, 101)
"""The ids ``domain_coordinator`` hands out by default."""


def parse_range(spec: str) -> range:
    """``"LO-HI"`` (inclusive) or ``"N"`` as a range of domain ids; ValueError otherwise."""
    lo, sep, hi = spec.strip().partition("-")
    try:
        first, last = int(lo), int(hi) if sep else int(lo)
    except ValueError:
        raise ValueError(f"domain range must be LO-HI or N, got {spec!r}") from None
    if not 0 <= first <= last <= 232:
        raise ValueError(f"domain range must lie within 0..232, got {spec!r}")
    return range(first, last + 1)


@dataclass
class Reservation:
    """A domain id held until :meth:`release`."""

    domain_id: int
    _context: Any

    def release(self) -> None:
        if self._context is not None:
            self._context.__exit__(None, None, None)
            self._context = None


def reserve_domain(candidates: range = COORDINATED, start: int = 0) -> Reservation:
    """The first id of ``candidates`` (from offset ``start``, cycling) that no other
    process on this host holds; RuntimeError when every one is taken."""
    from domain_coordinator import domain_id

    ids = list(candidates)
    order = itertools.islice(itertools.cycle(ids), start % len(ids), start % len(ids) + len(ids))
    tried = iter(list(order) + [None] * 100)

    def selector():
        value = next(tried)
        if value is None:
            raise RuntimeError(
                f"no free domain id in {ids[0]}..{ids[-1]}: every one is held by another run"
            )
        return value

    context = domain_id(selector)
    return Reservation(context.__enter__(), context)


def foreign_publishers(node, own: dict[str, int]) -> list[str]:
    """``topic: node (gid), ...`` for every topic of ``own`` with more publishers than
    this run owns there (``own[topic]``); empty when the domain is this run's alone."""
    found = []
    for name, mine in own.items():
        topic = node.resolve_topic_name(contract.relative(name))  # the loop's namespace
        if node.count_publishers(topic) <= mine:
            continue
        infos = node.get_publishers_info_by_topic(topic)
        if len(infos) <= mine:
            continue
        names = [publisher_name(i) for i in infos]
        found.append(f"{topic} has {len(infos)} publishers, expected {mine}: {', '.join(names)}")
    return found
