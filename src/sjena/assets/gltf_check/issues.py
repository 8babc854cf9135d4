"""What the checks find: one :class:`Issue` per problem, with its place in the document (a JSON
pointer, RFC 6901, or a byte offset into a GLB container), and the :class:`Findings` collector
every check reports to."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

#: Most issues one document keeps: a broken file with millions of bad elements must not take
#: unbounded memory for its report (the first error is what refuses it).
MAX_ISSUES = 2000


class Severity(enum.IntEnum):
    """ERROR: the file breaks a MUST of the glTF 2.0 specification (or of an extension it
    uses) and is refused. WARNING: it breaks a SHOULD, or holds something sjena ignores in a
    way the user would notice; shown. NOTE: harmless oddities; kept in the report only."""

    ERROR = 0
    WARNING = 1
    NOTE = 2


@dataclass(frozen=True)
class Issue:
    """One problem. ``code`` is sjena's short name for it (``bad-reference``,
    ``accessor-too-long``, ...); ``pointer`` the JSON pointer of the value at fault ("" for
    the whole document, "/" for its top-level object); ``offset`` the byte in a GLB file."""

    code: str
    message: str
    severity: Severity = Severity.ERROR
    pointer: str | None = None
    offset: int | None = None

    @property
    def where(self) -> str:
        if self.offset is not None:
            return f"byte {self.offset}"
        return self.pointer or ""

    def line(self) -> str:
        """``where: message``, or the message alone for the whole document."""
        return f"{self.where}: {self.message}" if self.where else self.message


def escape(key: object) -> str:
    """A key or index as one JSON pointer token (RFC 6901 section 3: ``~`` -> ``~0``,
    ``/`` -> ``~1``)."""
    return str(key).replace("~", "~0").replace("/", "~1")


def ptr(base: str, *keys: object) -> str:
    """The pointer ``base`` extended by ``keys``."""
    return base + "".join("/" + escape(k) for k in keys)


def at(pointer: str) -> str:
    """How an object's own pointer is printed: the top-level object is ``/``."""
    return pointer or "/"


@dataclass
class Findings:
    """Issues in the order they were found; the checks run from the most fundamental (the
    container, the JSON syntax) to the most derived (the accessors' data), so the first error
    is the one to name."""

    issues: list[Issue] = field(default_factory=list)
    dropped: int = 0

    def add(self, issue: Issue) -> None:
        if len(self.issues) < MAX_ISSUES:
            self.issues.append(issue)
        else:
            self.dropped += 1

    def error(self, code: str, pointer: str, message: str) -> None:
        self.add(Issue(code, message, Severity.ERROR, pointer=pointer))

    def warning(self, code: str, pointer: str, message: str) -> None:
        self.add(Issue(code, message, Severity.WARNING, pointer=pointer))

    def note(self, code: str, pointer: str, message: str) -> None:
        self.add(Issue(code, message, Severity.NOTE, pointer=pointer))

    def byte_error(self, code: str, offset: int, message: str) -> None:
        self.add(Issue(code, message, Severity.ERROR, offset=offset))

    def byte_warning(self, code: str, offset: int, message: str) -> None:
        self.add(Issue(code, message, Severity.WARNING, offset=offset))

    def byte_note(self, code: str, offset: int, message: str) -> None:
        self.add(Issue(code, message, Severity.NOTE, offset=offset))

    @property
    def error_count(self) -> int:
        return sum(i.severity == Severity.ERROR for i in self.issues)


@dataclass(frozen=True)
class Report:
    """Everything found in one document, in the order found."""

    issues: tuple[Issue, ...]
    dropped: int = 0

    @property
    def errors(self) -> list[Issue]:
        return [i for i in self.issues if i.severity == Severity.ERROR]

    @property
    def warnings(self) -> list[Issue]:
        return [i for i in self.issues if i.severity == Severity.WARNING]

    @property
    def notes(self) -> list[Issue]:
        return [i for i in self.issues if i.severity == Severity.NOTE]

    @property
    def valid(self) -> bool:
        return not self.errors
