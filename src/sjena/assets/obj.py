"""Wavefront OBJ + MTL import: geometry through trimesh, materials parsed here.

trimesh reads the OBJ (faces triangulated, vertices split where uvs or normals differ, grouped by
``usemtl``); its MTL reader keeps only the colour map and skips files it cannot load without an
error, so the MTL is read here, strictly, with the texture options sjena uses:

* ``Ka``, ``Kd``, ``Ks``, ``Ns``: ambient, diffuse, specular reflectance and exponent;
* ``map_Kd`` (sRGB colour map) with ``-o`` / ``-s`` (uv offset and scale) and ``-clamp on``;
* ``norm``, ``map_Bump``, ``map_bump``, ``bump`` as a tangent-space normal map (OpenGL
  convention, as Blender writes them) with ``-bm`` as its strength. A grey bump map is a height
  map, which the renderer does not take directly: ``sjena normalmap`` converts it.

OBJ's texture coordinates have v up, as sjena's. Faces without ``vn`` normals get flat normals
(as glTF requires for meshes without normals); tangents are generated (MikkTSpace-compatible,
mirrored vertices split) for meshes with a normal map.
"""

from __future__ import annotations

import math
import shlex
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry.tangents import generate_tangents, split_mirrored_vertices
from ..scene.model import ColorSpace, Material, Mesh, Node, Scene, Texture, Wrap
from ..textures.heightmap import read_image

# Number of arguments of each MTL texture option (Wavefront MTL specification, "Texture map
# statements"); -o, -s and -t take one to three numbers.
_OPTION_ARGS = {"-bm": 1, "-blendu": 1, "-blendv": 1, "-boost": 1, "-cc": 1, "-clamp": 1,
                "-imfchan": 1, "-mm": 2, "-texres": 1, "-type": 1}
_VECTOR_OPTIONS = ("-o", "-s", "-t")
_BUMP_KEYS = ("norm", "map_bump", "bump")
#: Texels whose red, green and blue differ by at most this make an image "grey" (a height map).
_GREY_TOLERANCE = 2


@dataclass
class _MapRef:
    file: Path
    options: dict
    where: str  # "file.mtl: line N: key"


@dataclass
class _MtlEntry:
    name: str
    where: str
    values: dict = field(default_factory=dict)
    maps: dict = field(default_factory=dict)


def _parse_map(tokens: list[str], where: str, folder: Path) -> _MapRef:
    opts: dict = {}
    i = 0
    while i < len(tokens) and tokens[i].startswith("-") and not _is_number(tokens[i]):
        opt = tokens[i].lower()
        if opt in _VECTOR_OPTIONS:
            j = i + 1
            while j < len(tokens) and j <= i + 3 and _is_number(tokens[j]):
                j += 1
            if j == i + 1:
                raise InputError(f"{where}: option {opt}: expected 1 to 3 numbers")
            opts[opt] = [float(t) for t in tokens[i + 1:j]]
            i = j
        elif opt in _OPTION_ARGS:
            n = _OPTION_ARGS[opt]
            if i + n >= len(tokens):
                raise InputError(f"{where}: option {opt}: expected {n} value(s) and a file name")
            opts[opt] = tokens[i + 1:i + 1 + n]
            i += 1 + n
        else:
            raise InputError(f"{where}: unknown texture option {tokens[i]!r}")
    if i >= len(tokens):
        raise InputError(f"{where}: expected a texture file name")
    return _MapRef(folder / " ".join(tokens[i:]), opts, where)


def _is_number(token: str) -> bool:
    try:
        return math.isfinite(float(token))
    except ValueError:
        return False


def parse_mtl(path: Path) -> dict[str, _MtlEntry]:
    """The materials of an MTL file by name; raises :class:`InputError` naming file and line."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise InputError(f"{path}: material library not found") from None
    except OSError as e:
        raise InputError(f"{path}: cannot read ({e.strerror})") from None
    out: dict[str, _MtlEntry] = {}
    current: _MtlEntry | None = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        key, _, rest = line.partition(" ")
        key = key.lower()
        where = f"{path.name}: line {lineno}: {key}"
        if key == "newmtl":
            current = out[rest.strip()] = _MtlEntry(rest.strip(), where)
            continue
        if current is None:
            raise InputError(f"{where}: comes before any newmtl")
        if key in ("ka", "kd", "ks"):
            nums = rest.split()
            if nums and nums[0] in ("spectral", "xyz"):
                raise InputError(f"{where}: only 'r g b' colours are supported")
            try:
                v = [float(x) for x in nums]
            except ValueError:
                raise InputError(f"{where}: expected 1 or 3 numbers, got {rest!r}") from None
            if len(v) not in (1, 3) or not all(math.isfinite(x) and x >= 0 for x in v):
                raise InputError(f"{where}: expected 1 or 3 numbers >= 0, got {rest!r}")
            current.values[key] = tuple(v * 3 if len(v) == 1 else v)
        elif key == "ns":
            try:
                current.values["ns"] = float(rest)
            except ValueError:
                raise InputError(f"{where}: expected a number, got {rest!r}") from None
            if not math.isfinite(current.values["ns"]) or current.values["ns"] < 0:
                raise InputError(f"{where}: expected a number >= 0, got {rest!r}")
        elif key == "map_kd" or key in _BUMP_KEYS:
            try:
                tokens = shlex.split(rest, posix=True)
            except ValueError as e:
                raise InputError(f"{where}: {e}") from None
            current.maps["bump" if key in _BUMP_KEYS else key] = _parse_map(
                tokens, where, path.parent)
        # Other statements (illum, d, Tr, Tf, Ni, Ke, map_Ks, ...) do not change sjena's
        # Blinn-Phong shading; docs/assets.md lists them as ignored.
    return out


def _texture(ref: _MapRef, color_space: ColorSpace, cache: dict) -> Texture:
    key = (ref.file, color_space, tuple(sorted((k, tuple(v)) for k, v in ref.options.items())))
    if key in cache:
        return cache[key]
    if not ref.file.is_file():
        raise InputError(f"{ref.where}: texture file '{ref.file.name}' not found (looked for "
                         f"{ref.file})")
    data = read_image(ref.file, "texture")
    if data.dtype != np.uint8:
        data = np.clip(np.rint(data.astype(np.float64) / 257.0), 0, 255).astype(np.uint8)
    clamp = ref.options.get("-clamp", ["off"])[0].lower() == "on"
    tex = cache[key] = Texture(data, color_space=color_space,
                               wrap=Wrap.CLAMP if clamp else Wrap.REPEAT, name=ref.file.name)
    return tex


def _uv_transform(ref: _MapRef) -> np.ndarray | None:
    o = ref.options.get("-o")
    s = ref.options.get("-s")
    if o is None and s is None:
        return None
    o = (list(o) + [0.0, 0.0])[:2] if o else [0.0, 0.0]
    s = (list(s) + [1.0, 1.0])[:2] if s else [1.0, 1.0]
    if abs(s[0] * s[1]) < 1e-12:
        raise InputError(f"{ref.where}: option -s: scale must not be 0")
    # MTL: texture coordinate = scale * uv + offset.
    return np.array([[s[0], 0.0, o[0]], [0.0, s[1], o[1]], [0.0, 0.0, 1.0]])


def _material(entry: _MtlEntry | None, name: str, cache: dict) -> Material:
    if entry is None:
        return Material(name=name)
    v = entry.values
    color_map = color_xf = normal_map = normal_xf = None
    strength = 1.0
    if "map_kd" in entry.maps:
        ref = entry.maps["map_kd"]
        color_map, color_xf = _texture(ref, ColorSpace.SRGB, cache), _uv_transform(ref)
    if "bump" in entry.maps:
        ref = entry.maps["bump"]
        normal_map = _texture(ref, ColorSpace.LINEAR, cache)
        rgb = normal_map.data.astype(np.int16)
        if rgb.shape[2] < 3 or (np.abs(rgb[..., 0] - rgb[..., 1]).max() <= _GREY_TOLERANCE
                                and np.abs(rgb[..., 1] - rgb[..., 2]).max() <= _GREY_TOLERANCE):
            raise InputError(f"{ref.where}: '{ref.file.name}' is a grey height (bump) map; "
                             "sjena takes normal maps: convert it with `sjena normalmap "
                             f"{ref.file.name} -o NORMAL.png` and use `norm NORMAL.png`")
        if "-bm" in ref.options:
            try:
                strength = float(ref.options["-bm"][0])
            except ValueError:
                raise InputError(f"{ref.where}: option -bm: expected a number") from None
            if not 0.0 <= strength <= 4.0:
                raise InputError(f"{ref.where}: option -bm: expected a number in [0, 4], got "
                                 f"{strength:g}")
        normal_xf = _uv_transform(ref)
    ns = v.get("ns", 32.0)
    return Material(ambient=v.get("ka", (1.0, 1.0, 1.0)), diffuse=v.get("kd", (0.8, 0.8, 0.8)),
                    specular=v.get("ks", (0.0, 0.0, 0.0)), shininess=max(ns, 1.0),
                    color_map=color_map, normal_map=normal_map, normal_map_strength=strength,
                    color_map_transform=color_xf, normal_map_transform=normal_xf, name=name)


class _NoImages:
    """trimesh resolver that serves the MTL but no images (they are loaded here, strictly)."""

    def __init__(self, folder: Path):
        self.folder = folder

    def get(self, name: str) -> bytes:
        if not name.lower().endswith(".mtl"):
            raise FileNotFoundError(name)
        return (self.folder / name).read_bytes()

    __getitem__ = get


def _mesh_from_chunk(chunk: dict, has_normal_map: bool, name: str, where: str) -> Mesh | None:
    pos = np.asarray(chunk["vertices"], dtype=np.float64)
    faces = np.asarray(chunk["faces"], dtype=np.int64)
    faces = faces.reshape(len(faces), -1) if faces.size else faces.reshape(0, 3)
    # trimesh keeps quads (and other same-size polygons) whole: fan them into triangles.
    tris = np.concatenate([faces[:, [0, k, k + 1]] for k in range(1, faces.shape[1] - 1)]
                          ) if faces.shape[1] >= 3 else faces.reshape(0, 3)
    if not len(tris):
        return None
    visual = chunk.get("visual")
    uv = getattr(visual, "uv", None)
    uv = np.zeros((len(pos), 2)) if uv is None else np.asarray(uv, dtype=np.float64)[:, :2]
    if len(uv) != len(pos):
        raise InputError(f"{where}: texture coordinates do not match the vertices")
    normals = chunk.get("vertex_normals")
    if normals is not None:
        normals = np.asarray(normals, dtype=np.float64)
        length = np.linalg.norm(normals, axis=1)
        if (length < 1e-12).any():
            raise InputError(f"{where}: a vn normal has zero length")
        normals = normals / length[:, None]
    else:
        pos, uv = pos[tris].reshape(-1, 3), uv[tris].reshape(-1, 2)
        face = np.cross(pos[1::3] - pos[0::3], pos[2::3] - pos[0::3])
        length = np.linalg.norm(face, axis=1, keepdims=True)
        keep = length[:, 0] > 0
        normals = np.repeat(face / np.where(length > 0, length, 1.0), 3, axis=0)
        tris = np.arange(len(pos)).reshape(-1, 3)[keep]
        if not len(tris):
            return None
    tangents = None
    if has_normal_map:
        pos, normals, uv, tris = split_mirrored_vertices(pos, normals, uv, tris)
        tangents = generate_tangents(pos, normals, uv, tris)
    return Mesh(pos, normals, uv, tris, tangents, name=name)


def load(path: str | Path) -> Scene:
    """A :class:`~sjena.scene.Scene` with one node per OBJ material group (identity transforms).

    Raises:
        InputError: missing or unreadable OBJ, MTL or texture; bad MTL statements; an OBJ
            with no faces. Messages name the file (and the MTL line).
    """
    from trimesh.exchange.obj import load_obj

    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: OBJ file not found" if not p.exists() else f"{p}: not a file")
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise InputError(f"{p}: cannot read ({e.strerror})") from None
    entries: dict[str, _MtlEntry] = {}
    for lineno, line in enumerate(text.splitlines(), start=1):
        if line.strip().lower().startswith("mtllib"):
            name = line.strip()[6:].strip()
            mtl = p.parent / name
            if not mtl.is_file():
                raise InputError(f"{p.name}: line {lineno}: mtllib: material library "
                                 f"'{name}' not found (looked for {mtl})")
            entries.update(parse_mtl(mtl))
    try:
        # trimesh warns (numpy RuntimeWarnings) about faces without uvs; the checks here cover it.
        with open(p, "rb") as fh, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            # maintain_order=True drops the uvs of quads (trimesh 4.x and 5.x); vertex order
            # does not matter here.
            parsed = load_obj(fh, resolver=_NoImages(p.parent), group_material=True,
                              maintain_order=False)
    except (ValueError, IndexError, TypeError) as e:
        raise InputError(f"{p.name}: not a valid OBJ file ({type(e).__name__}: {e})") from None
    geometry = parsed.get("geometry") or {}
    cache: dict = {}
    materials: dict = {}
    nodes = []
    for key, chunk in geometry.items():
        gname = Path(str(key)).name  # trimesh names an unnamed group by the file's path
        visual = chunk.get("visual")
        mat = getattr(visual, "material", None)
        mname = getattr(mat, "name", None)
        if mname not in materials:
            materials[mname] = _material(entries.get(mname), mname or "default", cache)
        material = materials[mname]
        textured = material.normal_map is not None or material.color_map is not None
        if textured and getattr(visual, "uv", None) is None:
            raise InputError(f"{p.name}: {gname}: material {mname!r} has textures but the faces "
                             "have no texture coordinates (f v/vt/vn)")
        mesh = _mesh_from_chunk(chunk, material.normal_map is not None, str(gname),
                                f"{p.name}: {gname}")
        if mesh is not None:
            nodes.append(Node(mesh, material, name=str(gname)))
    if not nodes:
        raise InputError(f"{p.name}: has no faces to draw")
    return Scene(nodes, name=p.stem)
