"""What the runner and its backends (local processes, Ray actors) share."""

from __future__ import annotations

import statistics
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from ..errors import InputError, SjenaError

#: The least time the default view timeout allows a view, seconds: a worker's first views
#: compile the renderer's shaders, which on a loaded machine, or llvmpipe, takes seconds.
VIEW_TIMEOUT_FLOOR_S = 120.0
#: The default view timeout is this many times the median view time seen so far (if more).
VIEW_TIMEOUT_FACTOR = 10.0
#: Views whose times the median is taken over (the latest).
VIEW_TIME_WINDOW = 255
#: How long a worker may take to start (imports, the EGL context, the scene) before it is
#: killed, seconds, or the view timeout where that is longer.
START_TIMEOUT_S = 120.0
#: Seconds between two heartbeats of a worker.
HEARTBEAT_S = 1.0
#: Workers a view may take down (killed as stuck, or dead while rendering it) before it is
#: given up and reported as failed: a view that hangs or crashes every renderer must not take
#: the whole run with it.
MAX_VIEW_ATTEMPTS = 3
#: The longest view timeout accepted, seconds (a day: past it, leave it unset).
MAX_VIEW_TIMEOUT_S = 86400.0


def check_view_timeout(value: float | None, name: str = "--view-timeout") -> float | None:
    """``value`` (seconds) if it is a usable view timeout, else one InputError line."""
    if value is None:
        return None
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and (
        0 < value <= MAX_VIEW_TIMEOUT_S)
    if not ok:
        raise InputError(f"{name}: expected seconds in (0, {MAX_VIEW_TIMEOUT_S:g}], got "
                         f"{value!r}")
    return float(value)


class ViewTimeout:
    """How long a worker may spend on one view (and stay silent) before it counts as stuck.

    ``fixed_s`` if given; else :data:`VIEW_TIMEOUT_FACTOR` times the median of the latest
    views' times (:meth:`record`), and at least :data:`VIEW_TIMEOUT_FLOOR_S`."""

    def __init__(self, fixed_s: float | None = None):
        self.fixed_s = fixed_s
        self._times: deque[float] = deque(maxlen=VIEW_TIME_WINDOW)
        self._derived = VIEW_TIMEOUT_FLOOR_S

    def record(self, seconds: float) -> None:
        """A finished view's time (render and encode, as the worker measured it)."""
        self._times.append(seconds)
        self._derived = max(VIEW_TIMEOUT_FLOOR_S,
                            VIEW_TIMEOUT_FACTOR * statistics.median(self._times))

    @property
    def seconds(self) -> float:
        return self.fixed_s if self.fixed_s is not None else self._derived

    def describe(self) -> str:
        if self.fixed_s is not None:
            return f"view timeout {self.fixed_s:g} s"
        return f"view timeout {self._derived:.0f} s, derived"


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
