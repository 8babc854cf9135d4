"""glTF import: a procedural NormalTangentTest / NormalTangentMirrorTest checked through
`sjena render --aov normal` against analytic world normals, tangents against the MikkTSpace
reference implementation, the container variants, samplers and texture transforms, and bad
files."""

import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sjena.assets import gltf
from sjena.geometry import primitives
from sjena.scene.model import Filter, Wrap

from ..helpers import angle_deg, fails_cleanly, ok, sjena
from .gltf_files import png_bytes, write_plane
from .tangent_plane import SIZE, analytic_normals, normal_map_png, plane_arrays


def _scene_file(folder, model):
    path = folder / "scene.toml"
    path.write_text(f'''
[camera]
eye = [0.0, 4.0, 0.0001]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov_y_deg = 30.0

[[objects]]
model = "{model}"

[[lights]]
type = "spot"
position = [0.0, 3.0, 0.0]
target = [0.0, 0.0, 0.0]
outer_cone_deg = 60.0
inner_cone_deg = 50.0
''')
    return path


@pytest.mark.parametrize("mirrored", [False, True], ids=["NormalTangentTest", "MirrorTest"])
@pytest.mark.parametrize("with_tangents", [True, False], ids=["tangents", "generated"])
def test_normal_tangent_test_through_the_cli(tmp_path, mirrored, with_tangents):
    p, n, uv, idx, t = plane_arrays(mirrored)
    write_plane(tmp_path / "plane.glb", p, n, uv, idx, tangents=t if with_tangents else None,
                normal_png=normal_map_png())
    out = tmp_path / "n.npy"
    ok(sjena("render", _scene_file(tmp_path, "plane.glb"), "--aov", "normal", "-o", out,
             "--size", f"{SIZE}x{SIZE}"))
    got = np.load(out)
    want, inside = analytic_normals(mirrored)
    assert inside.sum() > 1500
    err = angle_deg(got[inside], want[inside])
    assert err.max() < 2.0, err.max()


def test_generated_and_stored_tangents_agree(tmp_path):
    p, n, uv, idx, t = plane_arrays(True)
    write_plane(tmp_path / "a.glb", p, n, uv, idx, tangents=t, normal_png=normal_map_png())
    write_plane(tmp_path / "b.glb", p, n, uv, idx, normal_png=normal_map_png())
    a = gltf.load(tmp_path / "a.glb").draw_items()[0].mesh
    b = gltf.load(tmp_path / "b.glb").draw_items()[0].mesh
    assert np.allclose(a.tangents, b.tangents, atol=1e-6)
    assert (b.tangents[:, 3] == -1).all()


@pytest.mark.parametrize("mode", ["glb", "gltf", "embedded"])
def test_containers_give_the_same_scene(tmp_path, mode, renderer):
    p, n, uv, idx, t = plane_arrays(False)
    color = png_bytes(np.array([[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 0]]],
                               np.uint8))
    path = write_plane(tmp_path / f"m.{'glb' if mode == 'glb' else 'gltf'}", p, n, uv, idx,
                       tangents=t, normal_png=normal_map_png(), color_png=color, mode=mode,
                       normal_scale=0.5)
    scene = gltf.load(path)
    item = scene.draw_items()[0]
    mat = item.material
    assert mat.normal_map_strength == 0.5
    assert mat.color_map.color_space.value == "srgb" and mat.normal_map.color_space.value == \
        "linear"
    assert mat.color_map.data[0, 0].tolist() == [255, 0, 0]  # row 0 = image top
    assert np.allclose(item.mesh.uvs, np.stack([uv[:, 0], 1 - uv[:, 1]], 1))


def test_node_matrix_and_sampler_and_texture_transform(tmp_path):
    p, n, uv, idx, t = plane_arrays(False)
    m = np.eye(4)
    m[:3, 3] = (1.0, 2.0, 3.0)
    sampler = {"wrapS": 33648, "wrapT": 33071, "magFilter": 9728, "minFilter": 9985}
    khr = {"offset": [0.25, 0.5], "rotation": 0.3, "scale": [2.0, 3.0]}
    path = write_plane(tmp_path / "t.glb", p, n, uv, idx, tangents=t,
                       normal_png=normal_map_png(), node_matrix=m, sampler=sampler,
                       texture_transform=khr)
    item = gltf.load(path).draw_items()[0]
    assert np.allclose(item.world_from_object[0], m)
    tex = item.material.normal_map
    assert (tex.wrap, tex.wrap_v) == (Wrap.MIRROR, Wrap.CLAMP)
    assert (tex.mag_filter, tex.min_filter, tex.mip_filter) == (Filter.NEAREST, Filter.LINEAR,
                                                                Filter.NEAREST)
    # The transform on sjena's uvs must map every mesh uv to where glTF's maps the glTF uv.
    c, s = np.cos(0.3), np.sin(0.3)
    g_uv = np.array([[0.1, 0.7], [0.9, 0.2]])
    # KHR_texture_transform: R = [[cos, sin], [-sin, cos]] on glTF's uvs.
    g_out = (np.array([[c, s], [-s, c]]) @ (g_uv * [2.0, 3.0]).T).T + [0.25, 0.5]
    mat = item.material.normal_map_transform
    s_out = (mat @ np.c_[g_uv[:, 0], 1 - g_uv[:, 1], np.ones(2)].T).T[:, :2]
    assert np.allclose(s_out, np.c_[g_out[:, 0], 1 - g_out[:, 1]])


# ---------------------------------------------------------------------------------------------
# MikkTSpace reference


@pytest.fixture(scope="module")
def mikktspace(tmp_path_factory):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler for the MikkTSpace reference")
    src = Path(__file__).parents[1] / "mikktspace"
    lib = tmp_path_factory.mktemp("mikk") / "libmikk.so"
    subprocess.run([cc, "-O2", "-shared", "-fPIC", "-o", str(lib), str(src / "mikktspace.c"),
                    str(src / "shim.c"), "-lm"], check=True, capture_output=True)
    dll = ctypes.CDLL(str(lib))

    def run(p, n, uv, idx):
        arrays = [np.ascontiguousarray(a, np.float32) for a in (p, n, uv)]
        ind = np.ascontiguousarray(idx, np.uint32)
        out = np.zeros((len(ind) * 3, 4), np.float32)
        ptr = [a.ctypes.data_as(ctypes.c_void_p) for a in (*arrays, ind, out)]
        assert dll.mikk_tangents(len(ind), *ptr)
        return out.reshape(-1, 3, 4)

    return run


def _meshes():
    rng = np.random.default_rng(5)
    s = primitives.uv_sphere(segments=12, rings=6)
    jitter = (s.positions + rng.normal(0, 0.02, s.positions.shape),
              s.normals + rng.normal(0, 0.1, s.normals.shape),
              s.uvs @ np.array([[1.0, 0.3], [0.2, 1.5]]), s.indices)
    tor = primitives.torus(segments=12, sides=8)
    pl = primitives.plane(subdivisions=(4, 4))
    seam_uv = np.stack([np.abs(pl.positions[:, 0]) * 2, pl.uvs[:, 1]], axis=1)  # mirror at x=0
    return {"jittered sphere": jitter,
            "torus": (tor.positions, tor.normals, tor.uvs, tor.indices),
            "mirror-seam plane": (pl.positions, pl.normals, seam_uv, pl.indices)}


@pytest.mark.parametrize("name", list(_meshes()))
def test_imported_tangents_match_mikktspace(tmp_path, mikktspace, name):
    p, n, uv, idx = _meshes()[name]
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    # Written as glTF without tangents (glTF's v is down), imported, tangents generated.
    path = write_plane(tmp_path / "m.glb", p, n, np.stack([uv[:, 0], 1 - uv[:, 1]], 1), idx,
                       normal_png=normal_map_png())
    mesh = gltf.load(path).draw_items()[0].mesh
    ref = mikktspace(p, n, uv, idx)  # per corner, on sjena's (v up) uvs
    ours = mesh.tangents[mesh.indices.astype(np.int64)]
    assert np.allclose(mesh.positions[mesh.indices], np.asarray(p, np.float32)[idx])
    assert (ours[..., 3] == ref[..., 3]).all()
    assert np.abs(ours[..., :3] - ref[..., :3]).max() < 1e-4


# ---------------------------------------------------------------------------------------------
# bad files


def _good(tmp_path, mode="glb", **kw):
    p, n, uv, idx, t = plane_arrays(False)
    name = "bad.glb" if mode == "glb" else "bad.gltf"
    return write_plane(tmp_path / name, p, n, uv, idx, tangents=t, normal_png=normal_map_png(),
                       mode=mode, **kw)


def test_truncated_glb(tmp_path):
    path = _good(tmp_path)
    path.write_bytes(path.read_bytes()[:-100])
    line = fails_cleanly(sjena("render", path, "-o", tmp_path / "x.png", "--size", "32x32"),
                         "bad.glb", "truncated")
    assert not (tmp_path / "x.png").exists(), line


def test_missing_texture(tmp_path):
    path = _good(tmp_path, mode="gltf")
    (tmp_path / "bad_normal.png").unlink()
    fails_cleanly(sjena("render", path, "-o", tmp_path / "x.png", "--size", "32x32"),
                  "bad.gltf: /images/0/uri: image file 'bad_normal.png' not found")


def test_wrong_accessor_type(tmp_path):
    path = _good(tmp_path, position_type="VEC4")
    fails_cleanly(sjena("render", path, "-o", tmp_path / "x.png", "--size", "32x32"),
                  "bad.glb: /accessors/0: 4 element(s) of 16 bytes (stride 16) from byte 0 end "
                  "at byte 64, past the 48 bytes of buffer view 0 [accessor-too-long]")


def test_missing_buffer_and_bad_json(tmp_path):
    path = _good(tmp_path, mode="gltf")
    (tmp_path / "bad.bin").unlink()
    fails_cleanly(sjena("render", path, "-o", tmp_path / "x.png"),
                  "bad.gltf: /buffers/0/uri: buffer file 'bad.bin' not found")
    path.write_text("{ not json")
    fails_cleanly(sjena("render", path, "-o", tmp_path / "x.png"), "bad.gltf",
                  "invalid JSON at line 1 column 3")


def test_model_without_normals_gets_flat_normals(tmp_path, renderer):
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.5]], float)
    path = write_plane(tmp_path / "f.glb", p, None, None, np.array([[0, 1, 2]]))
    mesh = gltf.load(path).draw_items()[0].mesh
    face = np.cross(p[1] - p[0], p[2] - p[0])
    assert np.allclose(mesh.normals, face / np.linalg.norm(face), atol=1e-6)
