"""The property definitions of glTF 2.0's objects, as the walk in :mod:`.structure` checks
them: each object's properties in the order the specification's Properties Reference lists
them, their JSON types, ranges, allowed values, which are required and which need another.

A small vocabulary of value kinds (:class:`Num`, :class:`Str`, :class:`Ref`, ...) describes
each property; extension objects use the same vocabulary (:mod:`.schema_ext`). Rules that
relate several properties or objects are not here: they are checks of their own."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Num:
    """A JSON number (``integer``: with no fractional part, glTF 2.0 "JSON Encoding" item 5);
    never NaN or infinite."""

    integer: bool = False
    minimum: float | None = None
    maximum: float | None = None
    exclusive_min: bool = False
    exclusive_max: bool = False
    multiple_of: int | None = None


@dataclass(frozen=True)
class Str:
    """A JSON string; ``known``: the values the specification lists (others are warned about,
    as the schema allows any string for future use); ``pattern``: a regular expression it
    must match in full."""

    known: tuple[str, ...] = ()
    pattern: str | None = None


@dataclass(frozen=True)
class Bool:
    pass


@dataclass(frozen=True)
class Code:
    """An integer enumeration (componentType, mode, target, sampler filters); integers the
    specification does not list are warned about."""

    known: tuple[int, ...]


@dataclass(frozen=True)
class Ref:
    """The index of an object: ``collection`` is its array's path from the top-level object
    (``("accessors",)``), or, when ``local``, from the top-level object that holds the
    reference (an animation channel's sampler)."""

    collection: tuple[str, ...]
    noun: str
    local: bool = False


@dataclass(frozen=True)
class Obj:
    schema: str


@dataclass(frozen=True)
class Arr:
    item: Kind
    min_items: int = 1
    max_items: int | None = None
    unique: bool = False


@dataclass(frozen=True)
class Map:
    """A JSON object of any keys whose values are all of one kind (mesh attributes)."""

    value: Kind
    min_props: int = 1


Kind = Num | Str | Bool | Code | Ref | Obj | Arr | Map


@dataclass(frozen=True)
class Schema:
    """One object type. ``needs``: (property, the property it requires) pairs; ``one_of``:
    exactly one of these properties; ``extends_as``: the object type whose extensions it
    takes (a normalTextureInfo is a textureInfo); ``rule_after``: the property after which
    the object's own rule runs (the end when None)."""

    name: str
    props: tuple[tuple[str, Kind], ...]
    required: tuple[str, ...] = ()
    needs: tuple[tuple[str, str], ...] = ()
    one_of: tuple[str, ...] = ()
    extends_as: str | None = None
    rule_after: str | None = None
    names: frozenset[str] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", frozenset(p for p, _ in self.props)
                           | {"extensions", "extras"})


def _ref(collection: str, noun: str) -> Ref:
    return Ref((collection,), noun)


NAME = ("name", Str())
INDEX = Num(integer=True, minimum=0)
UNIT = Num(minimum=0.0, maximum=1.0)
VERSION = r"(0|[1-9][0-9]{0,8})\.(0|[1-9][0-9]{0,8})"
COMPONENT_TYPES = (5120, 5121, 5122, 5123, 5125, 5126)
ACCESSOR_TYPES = ("SCALAR", "VEC2", "VEC3", "VEC4", "MAT2", "MAT3", "MAT4")


def _schemas(*schemas: Schema) -> dict[str, Schema]:
    return {s.name: s for s in schemas}


CORE = _schemas(
    Schema("glTF", (
        ("extensionsUsed", Arr(Str(), unique=True)),
        ("extensionsRequired", Arr(Str(), unique=True)),
        ("accessors", Arr(Obj("accessor"))),
        ("animations", Arr(Obj("animation"))),
        ("asset", Obj("asset")),
        ("buffers", Arr(Obj("buffer"))),
        ("bufferViews", Arr(Obj("bufferView"))),
        ("cameras", Arr(Obj("camera"))),
        ("images", Arr(Obj("image"))),
        ("materials", Arr(Obj("material"))),
        ("meshes", Arr(Obj("mesh"))),
        ("nodes", Arr(Obj("node"))),
        ("samplers", Arr(Obj("sampler"))),
        ("scene", _ref("scenes", "scene")),
        ("scenes", Arr(Obj("scene"))),
        ("skins", Arr(Obj("skin"))),
        ("textures", Arr(Obj("texture"))),
    ), required=("asset",), needs=(("extensionsRequired", "extensionsUsed"),),
        rule_after="extensionsRequired"),
    Schema("asset", (
        ("copyright", Str()), ("generator", Str()), ("version", Str(pattern=VERSION)),
        ("minVersion", Str(pattern=VERSION)),
    ), required=("version",)),
    Schema("accessor", (
        ("bufferView", _ref("bufferViews", "buffer view")),
        ("byteOffset", INDEX),
        ("componentType", Code(COMPONENT_TYPES)),
        ("normalized", Bool()),
        ("count", Num(integer=True, minimum=1)),
        ("type", Str(known=ACCESSOR_TYPES)),
        ("max", Arr(Num(), max_items=16)),
        ("min", Arr(Num(), max_items=16)),
        ("sparse", Obj("accessor.sparse")),
        NAME,
    ), required=("componentType", "count", "type"), needs=(("byteOffset", "bufferView"),)),
    Schema("accessor.sparse", (
        ("count", Num(integer=True, minimum=1)),
        ("indices", Obj("accessor.sparse.indices")),
        ("values", Obj("accessor.sparse.values")),
    ), required=("count", "indices", "values")),
    Schema("accessor.sparse.indices", (
        ("bufferView", _ref("bufferViews", "buffer view")),
        ("byteOffset", INDEX),
        ("componentType", Code((5121, 5123, 5125))),
    ), required=("bufferView", "componentType")),
    Schema("accessor.sparse.values", (
        ("bufferView", _ref("bufferViews", "buffer view")),
        ("byteOffset", INDEX),
    ), required=("bufferView",)),
    Schema("animation", (
        ("channels", Arr(Obj("animation.channel"))),
        ("samplers", Arr(Obj("animation.sampler"))),
        NAME,
    ), required=("channels", "samplers")),
    Schema("animation.channel", (
        ("sampler", Ref(("samplers",), "sampler of this animation", local=True)),
        ("target", Obj("animation.channel.target")),
    ), required=("sampler", "target")),
    Schema("animation.channel.target", (
        ("node", _ref("nodes", "node")),
        ("path", Str(known=("translation", "rotation", "scale", "weights"))),
    ), required=("path",)),
    Schema("animation.sampler", (
        ("input", _ref("accessors", "accessor")),
        ("interpolation", Str(known=("LINEAR", "STEP", "CUBICSPLINE"))),
        ("output", _ref("accessors", "accessor")),
    ), required=("input", "output")),
    Schema("buffer", (
        ("uri", Str()), ("byteLength", Num(integer=True, minimum=1)), NAME,
    ), required=("byteLength",)),
    Schema("bufferView", (
        ("buffer", _ref("buffers", "buffer")),
        ("byteOffset", INDEX),
        ("byteLength", Num(integer=True, minimum=1)),
        ("byteStride", Num(integer=True, minimum=4, maximum=252, multiple_of=4)),
        ("target", Code((34962, 34963))),
        NAME,
    ), required=("buffer", "byteLength")),
    Schema("camera", (
        ("orthographic", Obj("camera.orthographic")),
        ("perspective", Obj("camera.perspective")),
        ("type", Str(known=("perspective", "orthographic"))),
        NAME,
    ), required=("type",)),
    Schema("camera.orthographic", (
        ("xmag", Num()), ("ymag", Num()), ("zfar", Num(minimum=0.0, exclusive_min=True)),
        ("znear", Num(minimum=0.0)),
    ), required=("xmag", "ymag", "zfar", "znear")),
    Schema("camera.perspective", (
        ("aspectRatio", Num(minimum=0.0, exclusive_min=True)),
        ("yfov", Num(minimum=0.0, exclusive_min=True)),
        ("zfar", Num(minimum=0.0, exclusive_min=True)),
        ("znear", Num(minimum=0.0, exclusive_min=True)),
    ), required=("yfov", "znear")),
    Schema("image", (
        ("uri", Str()), ("mimeType", Str()), ("bufferView", _ref("bufferViews", "buffer view")),
        NAME,
    ), one_of=("uri", "bufferView"), needs=(("bufferView", "mimeType"),)),
    Schema("material", (
        NAME,
        ("pbrMetallicRoughness", Obj("material.pbrMetallicRoughness")),
        ("normalTexture", Obj("material.normalTextureInfo")),
        ("occlusionTexture", Obj("material.occlusionTextureInfo")),
        ("emissiveTexture", Obj("textureInfo")),
        ("emissiveFactor", Arr(UNIT, 3, 3)),
        ("alphaMode", Str(known=("OPAQUE", "MASK", "BLEND"))),
        ("alphaCutoff", Num(minimum=0.0)),
        ("doubleSided", Bool()),
    )),
    Schema("material.pbrMetallicRoughness", (
        ("baseColorFactor", Arr(UNIT, 4, 4)),
        ("baseColorTexture", Obj("textureInfo")),
        ("metallicFactor", UNIT),
        ("roughnessFactor", UNIT),
        ("metallicRoughnessTexture", Obj("textureInfo")),
    )),
    Schema("textureInfo", (
        ("index", _ref("textures", "texture")), ("texCoord", INDEX),
    ), required=("index",)),
    Schema("material.normalTextureInfo", (
        ("index", _ref("textures", "texture")), ("texCoord", INDEX), ("scale", Num()),
    ), required=("index",), extends_as="textureInfo"),
    Schema("material.occlusionTextureInfo", (
        ("index", _ref("textures", "texture")), ("texCoord", INDEX), ("strength", UNIT),
    ), required=("index",), extends_as="textureInfo"),
    Schema("mesh", (
        ("primitives", Arr(Obj("mesh.primitive"))), ("weights", Arr(Num())), NAME,
    ), required=("primitives",)),
    Schema("mesh.primitive", (
        ("attributes", Map(_ref("accessors", "accessor"))),
        ("indices", _ref("accessors", "accessor")),
        ("material", _ref("materials", "material")),
        ("mode", Code((0, 1, 2, 3, 4, 5, 6))),
        ("targets", Arr(Map(_ref("accessors", "accessor")))),
    ), required=("attributes",)),
    Schema("node", (
        ("camera", _ref("cameras", "camera")),
        ("children", Arr(_ref("nodes", "node"), unique=True)),
        ("skin", _ref("skins", "skin")),
        ("matrix", Arr(Num(), 16, 16)),
        ("mesh", _ref("meshes", "mesh")),
        ("rotation", Arr(Num(minimum=-1.0, maximum=1.0), 4, 4)),
        ("scale", Arr(Num(), 3, 3)),
        ("translation", Arr(Num(), 3, 3)),
        ("weights", Arr(Num())),
        NAME,
    ), needs=(("skin", "mesh"), ("weights", "mesh"))),
    Schema("sampler", (
        ("magFilter", Code((9728, 9729))),
        ("minFilter", Code((9728, 9729, 9984, 9985, 9986, 9987))),
        ("wrapS", Code((33071, 33648, 10497))),
        ("wrapT", Code((33071, 33648, 10497))),
        NAME,
    )),
    Schema("scene", (("nodes", Arr(_ref("nodes", "node"), unique=True)), NAME)),
    Schema("skin", (
        ("inverseBindMatrices", _ref("accessors", "accessor")),
        ("skeleton", _ref("nodes", "node")),
        ("joints", Arr(_ref("nodes", "node"), unique=True)),
        NAME,
    ), required=("joints",)),
    Schema("texture", (
        ("sampler", _ref("samplers", "sampler")), ("source", _ref("images", "image")), NAME,
    )),
)


def in_range(value: float, kind: Num) -> bool:
    """Whether the finite number ``value`` is within ``kind``'s bounds."""
    if kind.minimum is not None and (value < kind.minimum or
                                     (kind.exclusive_min and value == kind.minimum)):
        return False
    return not (kind.maximum is not None and (value > kind.maximum or
                                              (kind.exclusive_max and value == kind.maximum)))


def bounds_text(kind: Num) -> str:
    lo = hi = ""
    if kind.minimum is not None:
        lo = f"{'>' if kind.exclusive_min else '>='} {kind.minimum:g}"
    if kind.maximum is not None:
        hi = f"{'<' if kind.exclusive_max else '<='} {kind.maximum:g}"
    return " and ".join(t for t in (lo, hi) if t) or "finite"


def is_finite(value: float) -> bool:
    return math.isfinite(value)
