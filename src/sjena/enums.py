"""Turning user-given names into enum members, with one error message for all of them.

String-valued enums (``Pipeline``, ``Wrap``, ...) are named by their values, integer ones
(``ShadowFilter``, ``AOV``) by their member names; either way without regard to case, since
names arrive from the CLI, scene files and keyword arguments alike.
"""

from __future__ import annotations

import enum
import functools
from typing import TypeVar

from .errors import InputError

E = TypeVar("E", bound=enum.Enum)


def enum_label(member: enum.Enum) -> str:
    """The name a user writes for ``member``: its value if that is a string, else its name."""
    return member.value if isinstance(member.value, str) else member.name.lower()


@functools.cache
def _by_label(cls: type[E]) -> dict[str, E]:
    # Settings are built per render() call: a dict lookup, not a walk over the members.
    return {enum_label(m): m for m in cls}


def parse_enum(cls: type[E], value, field: str) -> E:
    """``value`` as a member of ``cls``: a member passes through, a label (any case) is looked up.

    Raises:
        InputError: ``"{field}: expected one of 'a', 'b', got 'x'"``.
    """
    if isinstance(value, cls):
        return value
    if isinstance(value, str):
        member = _by_label(cls).get(value.lower())
        if member is not None:
            return member
    allowed = ", ".join(repr(enum_label(m)) for m in cls)
    raise InputError(f"{field}: expected one of {allowed}, got {value!r}")
