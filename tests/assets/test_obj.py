"""OBJ + MTL import: geometry through trimesh, map_Kd and norm / map_Bump -bm, and errors."""

import numpy as np
from PIL import Image

from sjena.assets import obj
from sjena.scene.model import Camera

from ..helpers import angle_deg, fails_cleanly, sjena
from ..render.small_scenes import top_down_light
from .tangent_plane import SIZE, analytic_normals, region_normals_ts

# The plane of tangent_plane.py: 2 x 2 m at y = 0 facing +Y; OBJ's vt has v up as sjena's.
OBJ = """mtllib plane.mtl
v -1 0 1
v 1 0 1
v 1 0 -1
v -1 0 -1
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 1 0
usemtl tiles
f 1/1/1 2/2/1 3/3/1 4/4/1
"""


def _files(folder, bump_line="norm -bm 0.5 normal.png", with_normals=True):
    from sjena.textures.procedural import encode_normals

    n = np.repeat(np.repeat(region_normals_ts(), 16, axis=0), 16, axis=1)
    Image.fromarray(encode_normals(n)).save(folder / "normal.png")
    Image.fromarray(np.full((4, 4, 3), (200, 100, 50), np.uint8)).save(folder / "color.png")
    Image.fromarray(np.full((4, 4), 128, np.uint8)).save(folder / "height.png")
    (folder / "plane.mtl").write_text(f"newmtl tiles\nKa 1 1 1\nKd 0.6 0.5 0.4\nKs 0.2 0.2 0.2\n"
                                      f"Ns 40\nmap_Kd -s 2 2 color.png\n{bump_line}\n")
    text = OBJ if with_normals else OBJ.replace("vn 0 1 0\n", "").replace(
        "f 1/1/1 2/2/1 3/3/1 4/4/1", "f 1/1 2/2 3/3 4/4")
    (folder / "plane.obj").write_text(text)
    return folder / "plane.obj"


def test_obj_materials_and_maps(tmp_path):
    scene = obj.load(_files(tmp_path))
    (item,) = scene.draw_items()
    m = item.material
    assert m.diffuse == (0.6, 0.5, 0.4) and m.shininess == 40.0
    assert m.color_map.data[0, 0].tolist() == [200, 100, 50]
    assert np.allclose(m.color_map_transform, [[2, 0, 0], [0, 2, 0], [0, 0, 1]])
    assert m.normal_map_strength == 0.5
    assert m.normal_map.color_space.value == "linear"
    assert np.allclose(item.mesh.normals, [0, 1, 0])
    # uvs are kept as OBJ has them (v up): the vertex at -Z has v = 1
    top = item.mesh.positions[:, 2] < 0
    assert np.allclose(item.mesh.uvs[top, 1], 1) and np.allclose(item.mesh.uvs[~top, 1], 0)


def test_obj_normal_map_through_the_renderer(tmp_path, renderer):
    path = _files(tmp_path, bump_line="map_Bump normal.png")
    scene = obj.load(path)
    scene.camera = Camera(eye=(0.0, 4.0, 0.0001), target=(0, 0, 0), up=(0, 0, -1),
                          fov_y_deg=30.0)
    scene.lights = [top_down_light()]
    got = renderer.render(scene, (SIZE, SIZE), aov="normal")
    want, inside = analytic_normals(False)
    assert angle_deg(got[inside], want[inside]).max() < 2.0


def test_obj_without_normals_gets_flat_ones(tmp_path):
    scene = obj.load(_files(tmp_path, with_normals=False))
    mesh = scene.draw_items()[0].mesh
    assert np.allclose(mesh.normals, [0, 1, 0], atol=1e-6)


def test_obj_errors_exit_2(tmp_path):
    path = _files(tmp_path, bump_line="bump height.png")
    fails_cleanly(sjena("render", path, "-o", tmp_path / "x.png", "--size", "16x16"),
                  "plane.mtl: line 7: bump: 'height.png' is a grey height (bump) map",
                  "sjena normalmap")
    path = _files(tmp_path, bump_line="norm missing.png")
    fails_cleanly(sjena("render", path, "-o", tmp_path / "x.png", "--size", "16x16"),
                  "plane.mtl: line 7: norm: texture file 'missing.png' not found")
    (tmp_path / "plane.mtl").unlink()
    fails_cleanly(sjena("render", path, "-o", tmp_path / "x.png", "--size", "16x16"),
                  "plane.obj: line 1: mtllib: material library 'plane.mtl' not found")
    assert not (tmp_path / "x.png").exists()
