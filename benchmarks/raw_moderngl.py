"""The floor: a minimal two-pass shadow-mapping renderer written straight on moderngl.

What any moderngl program must do to draw the ``shadows`` scene with a spot-light shadow, and
nothing more: per frame a depth pass from the spot light into a 2048 depth texture (casters only,
one draw per object, slope-scaled polygon offset), then a lit pass (Blinn-Phong, the spot cone,
a ``sampler2DShadow`` lookup with linear filtering: one bilinear 2x2 PCF compare, where sjena's
default PCF takes four), one draw per object with its model matrix and colour as uniforms, sRGB
encoded in the shader, and the same readback as ``sjena.Renderer.render`` (3 bytes a pixel,
flipped to row 0 at the top, into a numpy array). No textures, no normal maps, no caching: it
does less shading work per pixel than sjena and re-renders the shadow map every frame.

It reads the scene that ``common.export_scene`` wrote, so meshes, transforms, camera and size
are exactly sjena's. Standalone::

    python benchmarks/raw_moderngl.py --size 640x480 --frames 100 [--png raw.png]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import moderngl
import numpy as np

try:
    from common import light_frustum, load_export, look_at, perspective
except ImportError:  # imported as benchmarks.raw_moderngl
    from .common import light_frustum, load_export, look_at, perspective

DEPTH_VS = """
#version 330 core
uniform mat4 u_light_clip_from_object;
in vec3 a_position;
void main() { gl_Position = u_light_clip_from_object * vec4(a_position, 1.0); }
"""
DEPTH_FS = """
#version 330 core
void main() {}
"""
LIT_VS = """
#version 330 core
uniform mat4 u_clip_from_world;
uniform mat4 u_light_clip_from_world;
uniform mat4 u_world_from_object;
uniform mat3 u_normal_from_object;
in vec3 a_position;
in vec3 a_normal;
out vec3 v_world;
out vec3 v_normal;
out vec4 v_light_clip;
void main() {
    vec4 world = u_world_from_object * vec4(a_position, 1.0);
    v_world = world.xyz;
    v_normal = u_normal_from_object * a_normal;
    v_light_clip = u_light_clip_from_world * world;
    gl_Position = u_clip_from_world * world;
}
"""
LIT_FS = """
#version 330 core
uniform sampler2DShadow u_shadow;
uniform vec3 u_eye;
uniform vec3 u_light_position;
uniform vec3 u_light_direction;
uniform vec3 u_la;
uniform vec3 u_ld;
uniform vec3 u_ls;
uniform vec2 u_cone;  // cos(outer), cos(inner)
uniform vec3 u_ma;
uniform vec3 u_md;
uniform vec3 u_ms;
uniform float u_shininess;
uniform float u_bias;
in vec3 v_world;
in vec3 v_normal;
in vec4 v_light_clip;
out vec4 frag;
vec3 srgb(vec3 c) {
    return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}
void main() {
    vec3 n = normalize(v_normal);
    vec3 l = normalize(u_light_position - v_world);
    vec3 v = normalize(u_eye - v_world);
    vec3 h = normalize(l + v);
    float cone = smoothstep(u_cone.x, u_cone.y, dot(-l, u_light_direction));
    vec3 s = v_light_clip.xyz / v_light_clip.w * 0.5 + 0.5;
    float lit = 1.0;
    if (all(greaterThan(s, vec3(0.0))) && all(lessThan(s, vec3(1.0))))
        lit = texture(u_shadow, vec3(s.xy, s.z - u_bias));
    float nl = max(dot(n, l), 0.0);
    float spec = nl > 0.0 ? pow(max(dot(n, h), 0.0), u_shininess) : 0.0;
    vec3 c = u_ma * u_la + cone * lit * (u_md * u_ld * nl + u_ms * u_ls * spec);
    frag = vec4(srgb(clamp(c, 0.0, 1.0)), 1.0);
}
"""


def _mat(m: np.ndarray) -> bytes:
    return np.ascontiguousarray(m.T, dtype=np.float32).tobytes()  # GLSL: column-major


class RawRenderer:
    """Both passes, every frame, on ``ctx``, for the exported scene at ``size``."""

    def __init__(self, ctx: moderngl.Context, meta: dict, arrays: dict, size: tuple[int, int]):
        self.ctx, self.meta, self.size = ctx, meta, tuple(size)
        w, h = self.size
        self.depth_prog = ctx.program(vertex_shader=DEPTH_VS, fragment_shader=DEPTH_FS)
        self.lit_prog = ctx.program(vertex_shader=LIT_VS, fragment_shader=LIT_FS)
        light = meta["light"]
        self.map_size = int(light["map_size"])
        self.shadow_tex = ctx.depth_texture((self.map_size, self.map_size))
        self.shadow_tex.compare_func = "<="
        self.shadow_tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.shadow_tex.repeat_x = self.shadow_tex.repeat_y = False
        self.shadow_fbo = ctx.framebuffer(depth_attachment=self.shadow_tex)
        self.fbo = ctx.framebuffer([ctx.renderbuffer((w, h), 4)], ctx.depth_renderbuffer((w, h)))
        self.query = ctx.query(time=True)
        self.objects = []
        for obj in meta["objects"]:
            key = obj["key"]
            pos, nrm = arrays[f"{key}_positions"], arrays[f"{key}_normals"]
            vbo = ctx.buffer(np.hstack([pos, nrm]).astype(np.float32).tobytes())
            ibo = ctx.buffer(arrays[f"{key}_indices"].astype(np.uint32).tobytes())
            lit_vao = ctx.vertex_array(self.lit_prog, [(vbo, "3f 3f", "a_position", "a_normal")],
                                       index_buffer=ibo, index_element_size=4)
            depth_vao = ctx.vertex_array(self.depth_prog, [(vbo, "3f 12x", "a_position")],
                                         index_buffer=ibo, index_element_size=4)
            worlds = arrays[f"{key}_world"]
            normals = [np.linalg.inv(m[:3, :3]).T for m in worlds]
            self.objects.append((obj, lit_vao, depth_vao, worlds, normals))
        fov, near, far, view = light_frustum(meta, arrays)
        p, d = np.asarray(light["position"]), np.asarray(light["direction"])
        self.light_clip = perspective(fov, 1.0, near, far) @ view
        lp = self.lit_prog
        lp["u_shadow"].value = 0
        lp["u_light_position"].value = tuple(p)
        lp["u_light_direction"].value = tuple(d / np.linalg.norm(d))
        lp["u_la"].value, lp["u_ld"].value, lp["u_ls"].value = (
            tuple(light[k]) for k in ("ambient", "diffuse", "specular"))
        lp["u_cone"].value = (math.cos(math.radians(light["outer_cone_deg"])),
                              math.cos(math.radians(light["inner_cone_deg"])))
        lp["u_light_clip_from_world"].write(_mat(self.light_clip))
        lp["u_bias"].value = 0.0005
        bg = np.asarray(meta["background"])
        self.background = tuple(np.where(bg <= 0.0031308, 12.92 * bg,
                                         1.055 * bg ** (1 / 2.4) - 0.055))
        self.light = light
        self.shadow_done = False
        self.last_gpu_ms = float("nan")

    def draw(self, camera: dict, depth_pass: bool = True) -> None:
        """Render one frame into ``self.fbo`` (both passes; the depth pass only once if not
        ``depth_pass``)."""
        ctx = self.ctx
        w, h = self.size
        with self.query:
            if depth_pass or not self.shadow_done:
                self.shadow_fbo.use()
                self.shadow_fbo.clear(depth=1.0)
                ctx.enable_only(moderngl.DEPTH_TEST)
                ctx.polygon_offset = (self.light["slope_scale"], self.light["offset_units"])
                u = self.depth_prog["u_light_clip_from_object"]
                for obj, _, depth_vao, worlds, _ in self.objects:
                    if obj["casts_shadows"]:
                        for m in worlds:
                            u.write(_mat(self.light_clip @ m))
                            depth_vao.render(moderngl.TRIANGLES)
                ctx.polygon_offset = (0.0, 0.0)
                self.shadow_done = True
            self.fbo.use()
            ctx.viewport = (0, 0, w, h)
            self.fbo.clear(*self.background, 1.0, depth=1.0)
            ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
            lp = self.lit_prog
            clip = perspective(camera["fov_y_deg"], w / h, camera["near"], camera["far"]) @ \
                look_at(camera["eye"], camera["target"], camera["up"])
            lp["u_clip_from_world"].write(_mat(clip))
            lp["u_eye"].value = tuple(camera["eye"])
            self.shadow_tex.use(0)
            for obj, lit_vao, _, worlds, normals in self.objects:
                lp["u_ma"].value = tuple(obj["ambient"])
                lp["u_md"].value = tuple(obj["diffuse"])
                lp["u_ms"].value = tuple(obj["specular"])
                lp["u_shininess"].value = obj["shininess"]
                for m, nm in zip(worlds, normals, strict=True):
                    lp["u_world_from_object"].write(_mat(m))
                    lp["u_normal_from_object"].write(_mat(nm))
                    lit_vao.render(moderngl.TRIANGLES)

    def render(self, camera: dict, depth_pass: bool = True) -> np.ndarray:
        """One frame read back as sjena's ``render`` returns it: (H, W, 3) uint8, row 0 on top."""
        self.draw(camera, depth_pass)
        w, h = self.size
        raw = self.fbo.read(components=3, dtype="f1", alignment=1)
        img = np.ascontiguousarray(np.frombuffer(raw, np.uint8).reshape(h, w, 3)[::-1])
        self.last_gpu_ms = self.query.elapsed / 1e6
        return img


def bench(ctx, meta: dict, arrays: dict, size, frames: int, depth_pass: bool = True) -> dict:
    """Frames per second (with readback) and GPU ms by timer query over the exported cameras
    (cycled), after two warm-up frames."""
    r = RawRenderer(ctx, meta, arrays, size)
    cams = meta["cameras"]
    for k in range(2):
        r.render(cams[k % len(cams)], depth_pass)
    gpu = []
    t0 = time.perf_counter()
    for k in range(frames):
        r.render(cams[k % len(cams)], depth_pass)
        gpu.append(r.last_gpu_ms)
    dt = time.perf_counter() - t0
    return {"fps": frames / dt, "frames": frames, "gpu_ms": float(np.median(gpu)),
            "depth_pass_every_frame": depth_pass}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--size", default="640x480")
    p.add_argument("--frames", type=int, default=100)
    p.add_argument("--png", default=None, help="write the first frame here")
    a = p.parse_args(argv)
    size = tuple(int(v) for v in a.size.lower().split("x"))
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    from common import export_scene, orbit
    from sjena.gpu.context import create_context
    from sjena.scenes.builtin import load

    scene = load("shadows")
    with tempfile.TemporaryDirectory() as tmp:
        meta, arrays = load_export(export_scene(scene, orbit(scene.camera, 60), Path(tmp)))
    ctx = create_context()
    if a.png:
        from PIL import Image

        Image.fromarray(RawRenderer(ctx, meta, arrays, size).render(meta["cameras"][0])).save(
            a.png)
    print(json.dumps(bench(ctx, meta, arrays, size, a.frames)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
