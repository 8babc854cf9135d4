"""What the GPU's raster pipeline itself costs, apart from sjena: floors for the GPU targets.

On the GPU machine the H100's figures came out far above the targets' (1080p `shadows` in about
1 ms of GPU time where the target is 0.25 ms), and so did the raw-moderngl floor. This probe
times, by timer query on the same EGL context type sjena uses, passes that any renderer needs and
nothing else:

* ``clear``: clearing a 1920x1080 RGBA8 + depth framebuffer (and each of the two alone);
* ``fullscreen_flat``: one full-screen triangle, a constant colour (the cost of touching every
  pixel once through the fragment pipeline);
* ``fullscreen_gbuffer``: one full-screen triangle into three targets (two RGBA16F, one RGBA8),
  what a deferred renderer's G-buffer pass costs per pixel before any geometry;
* ``fullscreen_alu``: the same with ``ALU_ITERATIONS`` of arithmetic per pixel;
* ``compute_alu``: the same arithmetic in a compute shader writing the same image (GL 4.3; the
  device notes report fragment work far slower than compute on this GPU);
* ``cubes_depth``: N instanced cubes (24 vertices, 12 triangles each), depth only, the minimal
  vertex shader: the geometry front end's rate;
* ``cubes_varyings``: the same with 8 vec4 varyings into a fragment shader that sums them: what
  the forward pass's interpolants cost;
* ``compute_raster_cubes_depth``: the same cubes' depth rasterised in compute shaders instead
  (GL 4.3): a clear, then one invocation per triangle that projects it, culls back faces and
  writes each covered pixel's depth with ``imageAtomicMin`` (the visibility-buffer idea, here
  depth only: Kenzel et al., "A high-performance software graphics pipeline architecture for
  the GPU", SIGGRAPH 2018, and Unreal's Nanite rasterise small triangles this way). What a
  renderer that leaves this GPU's few graphics SMs would pay for visibility. Its depth image is
  compared with the raster pass's (coverage agreement, depth difference), so the time is for the
  same work.

And the readback at 640x480 RGB8, wall ms per frame of a clear, a read into one of two pixel
buffers and the copy of the other into numpy (render_many's pattern, moderngl's
``GL_DYNAMIC_DRAW`` buffers; ``GL_STREAM_READ`` ones, made through EGL, measured the same on the
H100: docs/performance.md). Beside them,
sjena's ``shadows`` at 640x480: render_many's wall ms per frame and render_to's without readback.

Run: ``python benchmarks/gpu_probe.py [--out probe.json] [--cubes 100000] [--quick]``. Prints a
table; ``--quick`` (a 160x90 target, 100 cubes, 3 repeats) only proves that it runs.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import numpy as np

SIZE = (1920, 1080)
ALU_ITERATIONS = 64
REPEATS = 30

FULLSCREEN_VS = """#version 330 core
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}"""
FLAT_FS = """#version 330 core
out vec4 f_color;
void main() { f_color = vec4(0.2, 0.4, 0.6, 1.0); }"""
GBUFFER_FS = """#version 330 core
layout(location = 0) out vec4 f_normal;
layout(location = 1) out vec4 f_position;
layout(location = 2) out vec4 f_albedo;
void main() {
    f_normal = vec4(0.0, 1.0, 0.0, 1.0);
    f_position = vec4(gl_FragCoord.xyz, 1.0);
    f_albedo = vec4(0.5, 0.5, 0.5, 1.0);
}"""
ALU_BODY = f"""
    vec2 p = pixel / vec2(u_size);
    vec3 c = vec3(p, 0.5);
    for (int i = 0; i < {ALU_ITERATIONS}; ++i) c = fract(c * 1.37 + sin(c.yzx * 3.1) * 0.25);
"""
ALU_FS = """#version 330 core
uniform ivec2 u_size;
out vec4 f_color;
void main() {
    vec2 pixel = gl_FragCoord.xy;
@BODY@
    f_color = vec4(c, 1.0);
}""".replace("@BODY@", ALU_BODY)


def _pixel_cs(image: str, body: str) -> str:
    """A compute shader of one invocation per pixel ``ij`` of a ``u_size`` image, 8x8 groups."""
    return f"""#version 430 core
layout(local_size_x = 8, local_size_y = 8) in;
{image}
uniform ivec2 u_size;
void main() {{
    ivec2 ij = ivec2(gl_GlobalInvocationID.xy);
    if (ij.x >= u_size.x || ij.y >= u_size.y) return;
{body}
}}"""


ALU_CS = _pixel_cs("layout(rgba8, binding = 0) writeonly uniform image2D u_out;",
                   "    vec2 pixel = vec2(ij) + 0.5;" + ALU_BODY
                   + "    imageStore(u_out, ij, vec4(c, 1.0));")
CUBE_VS = """#version 330 core
uniform mat4 u_clip_from_world;
in vec3 in_position;
in vec4 in_model_0; in vec4 in_model_1; in vec4 in_model_2; in vec4 in_model_3;
#ifdef VARYINGS
out vec4 v_a[8];
#endif
void main() {
    mat4 model = mat4(in_model_0, in_model_1, in_model_2, in_model_3);
    vec4 p = model * vec4(in_position, 1.0);
#ifdef VARYINGS
    for (int i = 0; i < 8; ++i) v_a[i] = p * float(i + 1);
#endif
    gl_Position = u_clip_from_world * p;
}"""
CUBE_FS = """#version 330 core
#ifdef VARYINGS
in vec4 v_a[8];
#endif
out vec4 f_color;
void main() {
    vec4 s = vec4(0.0);
#ifdef VARYINGS
    for (int i = 0; i < 8; ++i) s += v_a[i];
#endif
    f_color = vec4(fract(s.xyz), 1.0);
}"""


RASTER_CLEAR_CS = _pixel_cs("layout(r32ui, binding = 0) writeonly uniform uimage2D u_depth;",
                            "    imageStore(u_depth, ij, uvec4(0xFFFFFFFFu));")
RASTER_CS = """#version 430 core
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Positions { float positions[]; };
layout(std430, binding = 1) readonly buffer Indices { uint indices[]; };
layout(std430, binding = 2) readonly buffer Instances { mat4 world_from_object[]; };
layout(std430, binding = 3) buffer Counters { uint skipped; uint overflow; };
layout(r32ui, binding = 0) uniform uimage2D u_depth;
uniform mat4 u_clip_from_world;
uniform ivec2 u_size;
uniform uint u_triangles;   // per instance
uniform uint u_instances;
uniform int u_max_span;     // larger screen boxes are counted, not drawn (the cubes are small)

vec4 clip_vertex(mat4 m, uint i) {
    return m * vec4(positions[3u * i], positions[3u * i + 1u], positions[3u * i + 2u], 1.0);
}
vec3 window(vec4 c) {
    return vec3((c.xy / c.w * 0.5 + 0.5) * vec2(u_size), c.z / c.w * 0.5 + 0.5);
}
float edge(vec3 a, vec3 b, vec2 p) { return (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x); }

void main() {
    uint t = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
    if (t >= u_triangles * u_instances) return;
    uint instance = t / u_triangles, tri = t % u_triangles;
    mat4 m = u_clip_from_world * world_from_object[instance];
    vec4 c0 = clip_vertex(m, indices[3u * tri]);
    vec4 c1 = clip_vertex(m, indices[3u * tri + 1u]);
    vec4 c2 = clip_vertex(m, indices[3u * tri + 2u]);
    if (c0.w <= 0.0 || c1.w <= 0.0 || c2.w <= 0.0) { atomicAdd(skipped, 1u); return; }
    vec3 p0 = window(c0), p1 = window(c1), p2 = window(c2);
    float area = edge(p0, p1, p2.xy);
    if (area <= 0.0) return;  // back-facing (counter-clockwise fronts) or degenerate
    ivec2 lo = max(ivec2(floor(min(min(p0.xy, p1.xy), p2.xy))), ivec2(0));
    ivec2 hi = min(ivec2(ceil(max(max(p0.xy, p1.xy), p2.xy))), u_size - 1);
    if (hi.x - lo.x > u_max_span || hi.y - lo.y > u_max_span) { atomicAdd(overflow, 1u); return; }
    for (int y = lo.y; y <= hi.y; ++y) {
        for (int x = lo.x; x <= hi.x; ++x) {
            vec2 p = vec2(x, y) + 0.5;  // pixel centre, as the rasteriser samples
            float w0 = edge(p1, p2, p), w1 = edge(p2, p0, p), w2 = edge(p0, p1, p);
            if (w0 < 0.0 || w1 < 0.0 || w2 < 0.0) continue;
            float z = (w0 * p0.z + w1 * p1.z + w2 * p2.z) / area;
            // Non-negative floats order as their bits do: atomicMin on the bits is a depth test.
            if (z >= 0.0 && z <= 1.0) imageAtomicMin(u_depth, ivec2(x, y), floatBitsToUint(z));
        }
    }
}"""
RASTER_MAX_SPAN = 64


def _with_define(src: str, define: str | None) -> str:
    if not define:
        return src
    first, rest = src.split("\n", 1)
    return f"{first}\n#define {define}\n{rest}"


def _time(ctx, fn, repeats: int) -> float:
    """Median GPU milliseconds of ``fn`` over ``repeats`` timer queries (after a warm-up)."""
    fn()
    ctx.finish()
    out = []
    for _ in range(repeats):
        q = ctx.query(time=True)
        with q:
            fn()
        ctx.finish()
        out.append(q.elapsed / 1e6)
    return statistics.median(out)


def _cube_instances(n: int) -> np.ndarray:
    side = int(np.ceil(np.sqrt(n)))
    k = np.arange(n)
    m = np.zeros((n, 4, 4), dtype=np.float32)
    m[:, 0, 0] = m[:, 1, 1] = m[:, 2, 2] = 0.5
    m[:, 3, 3] = 1.0
    m[:, 3, 0] = (k % side) * 1.25 - side * 0.625  # column-major: translation in row 3
    m[:, 3, 2] = (k // side) * 1.25 - side * 0.625
    return m.reshape(n, 16)


def _cube() -> tuple[np.ndarray, np.ndarray]:
    from sjena.geometry.primitives import cube

    mesh = cube(1.0)
    return (np.ascontiguousarray(mesh.positions, dtype=np.float32),
            np.ascontiguousarray(mesh.indices, dtype=np.uint32))


def _view(n: int, aspect: float) -> np.ndarray:
    from sjena.scene import transforms as tf

    half = 0.625 * np.ceil(np.sqrt(n))
    view = tf.look_at((1.35 * half, 1.05 * half, 1.35 * half), (0, 0, 0), (0, 1, 0))
    proj = tf.perspective(45.0, aspect, 0.05 * half, 6.0 * half)
    return (proj @ view).astype(np.float32)


def probe(cubes: int, size=SIZE, repeats: int = REPEATS) -> dict:
    import moderngl

    from sjena.gpu.context import create_context

    try:  # compute shaders need 4.3; sjena itself asks for 3.3 core, which NVIDIA gives as 3.3
        ctx = moderngl.create_context(standalone=True, backend="egl", require=430)
    except Exception:
        ctx = create_context()
    out = {"renderer": ctx.info["GL_RENDERER"], "gl_version": ctx.info["GL_VERSION"],
           "version_code": ctx.version_code, "size": list(size), "cubes": cubes,
           "alu_iterations": ALU_ITERATIONS, "ms": {}}
    w, h = size
    fbo = ctx.framebuffer([ctx.texture((w, h), 4)], ctx.depth_renderbuffer((w, h)))
    fbo.use()
    ctx.viewport = (0, 0, w, h)
    empty = ctx.vertex_array(ctx.program(vertex_shader=FULLSCREEN_VS, fragment_shader=FLAT_FS), [])
    alu_prog = ctx.program(vertex_shader=FULLSCREEN_VS, fragment_shader=ALU_FS)
    alu_prog["u_size"].value = (w, h)
    alu = ctx.vertex_array(alu_prog, [])
    ms = out["ms"]
    ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
    ms["clear"] = _time(ctx, lambda: fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0), repeats)
    # The same clear split: the colour target alone, the depth buffer alone.
    color_only = ctx.framebuffer([ctx.texture((w, h), 4)])
    depth_only = ctx.framebuffer(depth_attachment=ctx.depth_renderbuffer((w, h)))
    ms["clear_color_only"] = _time(ctx, lambda: color_only.clear(0.0, 0.0, 0.0, 1.0), repeats)
    ms["clear_depth_only"] = _time(ctx, lambda: depth_only.clear(depth=1.0), repeats)
    fbo.use()
    ms["fullscreen_flat"] = _time(ctx, lambda: empty.render(moderngl.TRIANGLES, vertices=3),
                                  repeats)
    gbuffer = ctx.framebuffer([ctx.texture((w, h), 4, dtype="f2"),
                               ctx.texture((w, h), 4, dtype="f2"), ctx.texture((w, h), 4)])
    gb_vao = ctx.vertex_array(ctx.program(vertex_shader=FULLSCREEN_VS, fragment_shader=GBUFFER_FS),
                              [])
    gbuffer.use()
    ms["fullscreen_gbuffer"] = _time(ctx, lambda: gb_vao.render(moderngl.TRIANGLES, vertices=3),
                                     repeats)
    fbo.use()
    ms["fullscreen_alu"] = _time(ctx, lambda: alu.render(moderngl.TRIANGLES, vertices=3), repeats)
    try:
        cs = ctx.compute_shader(ALU_CS)
        cs["u_size"].value = (w, h)
        img = ctx.texture((w, h), 4)
        img.bind_to_image(0, read=False, write=True)
        ms["compute_alu"] = _time(ctx, lambda: cs.run((w + 7) // 8, (h + 7) // 8), repeats)
        # The same work both ways: the compute image must equal the fragment pass's.
        alu.render(moderngl.TRIANGLES, vertices=3)
        frag = np.frombuffer(fbo.read(components=4), np.uint8).astype(int)
        comp = np.frombuffer(img.read(), np.uint8).astype(int)
        out["compute_vs_fragment_max_diff"] = int(np.abs(frag - comp).max())
    except Exception as e:  # a GL 3.3 context has no compute shaders: say so in the table
        out["compute_error"] = f"{type(e).__name__}: {str(e).splitlines()[0][:120]}"

    positions, indices = _cube()
    vbo, ibo = ctx.buffer(positions), ctx.buffer(indices)
    inst = ctx.buffer(_cube_instances(cubes))
    clip = _view(cubes, w / h)
    ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
    draws = {}
    for name, define, color in (("cubes_depth", None, False),
                                ("cubes_varyings", "VARYINGS", True)):
        prog = ctx.program(vertex_shader=_with_define(CUBE_VS, define),
                           fragment_shader=_with_define(CUBE_FS, define))
        prog["u_clip_from_world"].write(clip.T.tobytes())
        vao = ctx.vertex_array(prog, [(vbo, "3f", "in_position"),
                                      (inst, "4f 4f 4f 4f/i", "in_model_0", "in_model_1",
                                       "in_model_2", "in_model_3")], index_buffer=ibo,
                               index_element_size=4)
        fbo.color_mask = (color,) * 4

        def draw(vao=vao):
            fbo.clear(depth=1.0)
            vao.render(moderngl.TRIANGLES, instances=cubes)
        ms[name] = _time(ctx, draw, repeats)
        draws[name] = draw
    fbo.color_mask = (True,) * 4
    ms["cubes_clear_only"] = _time(ctx, lambda: fbo.clear(depth=1.0), repeats)
    if "compute_alu" in ms:  # a GL 4.3 context
        fbo.color_mask = (False,) * 4
        draws["cubes_depth"]()
        fbo.color_mask = (True,) * 4
        raster_depth = np.frombuffer(fbo.read(components=1, attachment=-1, dtype="f4"),
                                     np.float32).reshape(h, w)
        out["compute_raster"] = _compute_raster(ctx, cubes, clip, positions, indices, inst,
                                                raster_depth, ms, repeats)
    return out


def _compute_raster(ctx, cubes, clip, positions, indices, inst, raster_depth, ms, repeats):
    """Time RASTER_CS on the cubes and compare its depth image with the raster pass's."""
    h, w = raster_depth.shape
    clear = ctx.compute_shader(RASTER_CLEAR_CS)
    clear["u_size"].value = (w, h)
    cs = ctx.compute_shader(RASTER_CS)
    cs["u_clip_from_world"].write(clip.T.tobytes())
    cs["u_size"].value = (w, h)
    triangles = indices.size // 3
    cs["u_triangles"].value = triangles
    cs["u_instances"].value = cubes
    cs["u_max_span"].value = RASTER_MAX_SPAN
    depth = ctx.texture((w, h), 1, dtype="u4")
    depth.bind_to_image(0, read=True, write=True)
    counters = ctx.buffer(reserve=8)
    for binding, buf in enumerate((ctx.buffer(positions), ctx.buffer(indices), inst, counters)):
        buf.bind_to_storage_buffer(binding)
    groups = -(-triangles * cubes // 64)
    gx = min(groups, 65535)
    gy = -(-groups // gx)

    def frame():
        clear.run(-(-w // 8), -(-h // 8))
        ctx.memory_barrier()  # the clear's image stores before the depth tests read them
        cs.run(gx, gy)
        ctx.memory_barrier()
    ms["compute_raster_cubes_depth"] = _time(ctx, frame, repeats)
    counters.write(np.zeros(2, np.uint32).tobytes())
    frame()
    ctx.finish()
    bits = np.frombuffer(depth.read(), np.uint32).reshape(h, w)
    mine = np.where(bits == 0xFFFFFFFF, 1.0, bits.view(np.float32))
    both = (mine < 1.0) & (raster_depth < 1.0)
    skipped, overflow = (int(v) for v in np.frombuffer(counters.read(), np.uint32))
    return {"coverage_agreement": float(((mine < 1.0) == (raster_depth < 1.0)).mean()),
            "covered_fraction": float((raster_depth < 1.0).mean()),
            "depth_diff_p999": float(np.percentile(np.abs(mine - raster_depth)[both], 99.9))
            if both.any() else None,
            "triangles_behind_the_eye": skipped, "triangles_too_large": overflow}


def readback(size=(640, 480), frames: int = 400) -> dict:
    """Wall ms per frame of clear + read into one of two PBOs + copy of the other into numpy."""
    import time

    import moderngl

    from sjena import Renderer, RenderSettings
    from sjena.scenes.builtin import load

    out = {}
    ctx = moderngl.create_context(standalone=True, backend="egl")
    w, h = size
    nbytes = w * h * 3
    fbo = ctx.simple_framebuffer((w, h))
    fbo.use()
    pbos = [ctx.buffer(reserve=nbytes, dynamic=True) for _ in range(2)]
    img = np.empty((h, w, 3), np.uint8)

    def frame(k):
        fbo.clear(k % 255 / 255, 0.3, 0.5, 1.0)
        fbo.read_into(pbos[k % 2], components=3, alignment=1)
        if k:
            pbos[(k - 1) % 2].read_into(img)
    for k in range(10):
        frame(k)
    t = time.perf_counter()
    for k in range(frames):
        frame(k)
    out["pbo_dynamic_draw"] = (time.perf_counter() - t) / frames * 1e3
    if int(img[0, 0, 1]) != round(0.3 * 255):
        out["pbo_wrong_pixel"] = img[0, 0].tolist()
    ctx.release()

    r = Renderer()
    scene = load("shadows")
    list(r.render_many(scene, [scene.camera] * 10, size, pipeline="raster"))
    t = time.perf_counter()
    for _ in r.render_many(scene, [scene.camera] * frames, size, pipeline="raster"):
        pass
    out["sjena_render_many"] = (time.perf_counter() - t) / frames * 1e3
    fbo = r.ctx.simple_framebuffer(size)
    for _ in range(10):
        r.render_to(fbo, scene, RenderSettings(pipeline="raster"))
    t = time.perf_counter()
    for _ in range(frames):
        r.render_to(fbo, scene, RenderSettings(pipeline="raster"))
    r.ctx.finish()
    out["sjena_render_to_no_readback"] = (time.perf_counter() - t) / frames * 1e3
    return out


def sjena_passes(cubes: int, size=SIZE, frames: int = 12) -> dict:
    """sjena's own GPU ms per frame (``FrameStats.gpu_ms``, maps cached) on ``shadows`` and on
    ``many`` with ``cubes`` cubes at ``size``: full shading, normal maps off, shadows off, and
    the visibility AOV (shadow lookup without the lighting), and the depth AOV without shadows."""
    sys.path.insert(0, str(Path(__file__).parent))
    from common import many_scene
    from sjena import Renderer
    from sjena.scenes.builtin import load

    r = Renderer()
    out = {}
    # depth_aov: the same geometry with next to no fragment work (view depth out, no shadows):
    # the scene's raster floor, what a deferred path's geometry pass could not go below.
    cases = {"full": {}, "no_normal_map": {"normal_mapping": False},
             "no_shadows": {"shadows": False}, "visibility_aov": {"aov": "visibility"},
             "depth_aov": {"aov": "depth", "shadows": False}}
    for name, scene in (("shadows", load("shadows")), (f"many_{cubes}", many_scene(cubes, "spot"))):
        for case, kw in cases.items():
            times = []
            for _ in range(frames):
                r.render(scene, size, pipeline="raster", **kw)  # the raster pass's costs
                times.append(r.last_stats.gpu_ms)
            out[f"{name} {case}"] = statistics.median(times[2:])  # after two warm-up frames
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, help="write the figures as JSON here")
    ap.add_argument("--cubes", type=int, default=100_000)
    ap.add_argument("--quick", action="store_true", help="160x90, 100 cubes, 3 repeats")
    args = ap.parse_args(argv)
    size, cubes, repeats = ((160, 90), 100, 3) if args.quick else (SIZE, args.cubes, REPEATS)
    res = probe(cubes, size, repeats)
    res["sjena_ms"] = sjena_passes(cubes, size, frames=4 if args.quick else 12)
    res["readback_wall_ms"] = readback((64, 48) if args.quick else (640, 480),
                                       frames=20 if args.quick else 400)
    print(f"## GPU probe: {res['renderer']}, {res['gl_version']}, {size[0]}x{size[1]}")
    print("| pass | GPU ms |\n| --- | --- |")
    for k, v in res["ms"].items():
        print(f"| {k} | {v:.3f} |")
    for k, v in res["sjena_ms"].items():
        print(f"| sjena {k} | {v:.3f} |")
    for k, v in res["readback_wall_ms"].items():
        print(f"| readback {k} (wall ms per frame) | {v if isinstance(v, str) else f'{v:.3f}'} |")
    if "compute_raster" in res:
        print("compute raster against the raster pass: " + ", ".join(
            f"{k} {v:.5g}" if isinstance(v, float) else f"{k} {v}"
            for k, v in res["compute_raster"].items()))
    if "compute_error" in res:
        print(f"compute shader: {res['compute_error']}")
    if args.out:
        args.out.write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
