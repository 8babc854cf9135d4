"""What the runner and its backends (local processes, Ray actors) share."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from ..errors import SjenaError


class BatchError(SjenaError):
    """A batch run could not go on (workers failing or dying); what finished is recorded."""


@dataclass
class Stop:
    """Set by the runner's signal handler. ``requested``: stop handing out views, finish those
    in flight. ``forced``: stop now (backends look at it between two messages, so a view being
    recorded is recorded whole, and counted)."""

    requested: bool = False
    forced: bool = False


@dataclass
class WorkerStats:
    """One worker's account of a run.

    Attributes:
        name: ``local-0``, ``ray-3``, ...
        device: the GL renderer and EGL device it rendered on ("" until it is ready).
        note: how its GPU was chosen, where that took a decision (CUDA -> EGL mapping).
        started, ready, last: ``time.perf_counter()`` at start, when its renderer was ready,
            at its last finished view.
        views: views it finished.
    """

    name: str
    device: str = ""
    note: str = ""
    started: float = field(default_factory=time.perf_counter)
    ready: float | None = None
    last: float | None = None
    views: int = 0

    @property
    def views_per_s(self) -> float:
        """Its views over its time from ready to its last view (0 before two points exist)."""
        if self.ready is None or self.last is None or self.last <= self.ready:
            return 0.0
        return self.views / (self.last - self.ready)


#: Backends call this with each batch of finished views; the runner records them.
OnResults = Callable[[list], None]
#: And this with one-line notices (a worker died and its views were handed out again).
Log = Callable[[str], None]
