"""What the renderer's passes share: value keys for change detection and uniform helpers."""

from __future__ import annotations

import dataclasses

import moderngl
import numpy as np

_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


def hashable(v):
    """``v`` as a dict key: arrays by shape and bytes, the rest as they are."""
    if isinstance(v, np.ndarray):
        return (v.shape, v.tobytes())
    return v


def value_key(obj) -> tuple:
    """A hashable snapshot of a dataclass's fields (a light's, a camera's), to tell whether it
    changed: arrays assigned to a field are compared by value."""
    names = _FIELD_NAMES.get(type(obj))
    if names is None:
        names = _FIELD_NAMES[type(obj)] = tuple(f.name for f in dataclasses.fields(obj))
    return (type(obj), *(hashable(getattr(obj, n)) for n in names))


def set_uniform(prog: moderngl.Program, name: str, value) -> None:
    """Set a uniform if the program kept it (the compiler drops unused ones per variant).
    ``Program.get``, not ``name in prog``: moderngl's Program has no ``__contains__``, so ``in``
    walks every member name through ``__iter__``, which costs more than the rest of a frame's
    uniform work."""
    member = prog.get(name, None)
    if member is not None:
        member.value = value
