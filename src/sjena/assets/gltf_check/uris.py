"""URIs of buffers and images (glTF 2.0 "URIs"): base64 data URIs (RFC 2397) and relative
paths (RFC 3986 section 4.2, percent-encoded); anything else (a scheme, an authority, an
absolute path) is allowed by the specification but not fetched by sjena."""

from __future__ import annotations

import base64
import binascii
import re
import urllib.parse
from dataclasses import dataclass

_SCHEME = re.compile(r"[A-Za-z][A-Za-z0-9+.\-]*")
# RFC 2045 section 5.1: type "/" subtype, each a token
_MEDIA_TYPE = re.compile(r"[A-Za-z0-9!#$&^_.+\-]+/[A-Za-z0-9!#$&^_.+\-]+")


class UriError(ValueError):
    """A URI that cannot be read as one (the message says why)."""


@dataclass(frozen=True)
class DataUri:
    media_type: str  # lower case
    data: bytes


@dataclass(frozen=True)
class PathUri:
    path: str  # percent-decoded, relative to the glTF file's folder


@dataclass(frozen=True)
class OtherUri:
    uri: str


def parse(uri: str) -> DataUri | PathUri | OtherUri:
    head, colon, rest = uri.partition(":")
    if colon and not any(c in head for c in "/?#"):
        if not _SCHEME.fullmatch(head):
            raise UriError(f"{uri[:40]!r} is not a URI: {head!r} before ':' is not a scheme "
                           "(percent-encode a ':' in a file name as %3A)" if head else
                           f"{uri[:40]!r} is not a URI: it has an empty scheme before ':'")
        if head.lower() == "data":
            return _data(rest)
        return OtherUri(uri)
    if uri.startswith(("/", "\\")):
        return OtherUri(uri)  # an absolute path or an authority ("//host")
    return PathUri(urllib.parse.unquote(uri))


def _data(rest: str) -> DataUri:
    meta, comma, payload = rest.partition(",")
    if not comma:
        raise UriError("malformed data URI: no ',' before the data")
    params = meta.split(";")
    media = params[0].lower() or "text/plain"  # RFC 2397 section 2: the default type
    if not _MEDIA_TYPE.fullmatch(media):
        raise UriError(f"malformed data URI: {params[0]!r} is not a media type")
    encoded = len(params) > 1 and params[-1].lower() == "base64"
    for param in params[1:-1] if encoded else params[1:]:
        if "=" not in param or param.startswith("="):
            raise UriError(f"malformed data URI: parameter {param!r} is not name=value")
    if not encoded:  # RFC 2397: without ";base64" the data is percent-encoded bytes
        return DataUri(media, urllib.parse.unquote_to_bytes(payload))
    try:
        data = base64.b64decode(payload, validate=True)
    except (binascii.Error, ValueError):
        raise UriError("malformed data URI: its data is not valid base64") from None
    return DataUri(media, data)
