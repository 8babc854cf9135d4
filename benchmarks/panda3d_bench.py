"""Panda3D 1.10 on the scene that ``common.export_scene`` wrote, as a ``peers.py`` worker.

Runs in Panda3D's own environment (made by benchmarks/peers_setup.sh), never in sjena's: it
imports only numpy, panda3d, Pillow and the stdlib-and-numpy helpers ``common`` and
``peer_worker``. Panda3D's headless EGL display (``p3headlessgl``), ShowBase's offscreen buffer
of the image's size, whose colour is copied to RAM after every frame (``getScreenshot``) and
turned into an (H, W, 3) uint8 array, row 0 on top, as sjena's ``render`` returns it. The scene:
the same meshes and world transforms as GeomNodes (Panda3D is z-up; a root node turns sjena's
y-up world into it), per-object Materials (ambient, diffuse, specular, shininess) shaded by the
GLSL program below, the spot light as a ``Spotlight`` casting shadows into Panda3D's own 2048
shadow buffer (its camera renders the casters every frame, as Panda3D does), an ambient light,
the same cameras. Standalone (one JSON line; ``--png`` writes the first camera's frame)::

    python panda3d_bench.py SCENE.json [--size 640x480] [--budget-s 3] [--png out.png]
    python panda3d_bench.py SCENE.json --serve      # the peers.py protocol (peer_worker.py)
"""

from __future__ import annotations

import math
import sys

import numpy as np

import peer_worker
from common import light_frustum

# Panda3D 1.10's shader generator (setShaderAuto) emits Cg: on a compatibility context Mesa
# rejects its profile ("The profile is not supported"), and a core context (gl-version 3 3, as
# here) has no Cg at all (GraphicsStateGuardian.getSupportsBasicShaders() is False), so the
# generator makes nothing and everything is drawn unlit white (both tried on llvmpipe). The
# documented alternative is a GLSL shader reading Panda3D's light inputs, among them the shadow
# map and shadow matrix that Panda3D renders and binds for a shadow-casting light
# (p3d_LightSource[i].shadowMap, .shadowViewMatrix: view space to the map's [0, 1] texture
# space). Panda3D creates the light's shadow buffer when a shader first asks for that map, in
# the middle of the first frame, which therefore samples no map: the worker's warm-up frames
# (peer_worker.WARMUP_FRAMES) come before any image is kept or timed.
# The shading is the raw floor's (benchmarks/raw_moderngl.py): Blinn-Phong, the spot cone, one
# hardware-filtered shadow compare (the map's FT_shadow filter: a bilinear 2x2 PCF), sRGB
# encoded in the shader.
VERT = """
#version 330
uniform mat4 p3d_ModelViewProjectionMatrix;
uniform mat4 p3d_ModelViewMatrix;
uniform mat3 p3d_NormalMatrix;
uniform struct { vec4 color; vec4 position; vec3 spotDirection;
                 sampler2DShadow shadowMap; mat4 shadowViewMatrix; } p3d_LightSource[1];
in vec4 p3d_Vertex;
in vec3 p3d_Normal;
out vec3 v_pos_vs;
out vec3 v_normal_vs;
out vec4 v_shadow;
void main() {
    vec4 pos_vs = p3d_ModelViewMatrix * p3d_Vertex;
    v_pos_vs = pos_vs.xyz;
    v_normal_vs = p3d_NormalMatrix * p3d_Normal;
    v_shadow = p3d_LightSource[0].shadowViewMatrix * pos_vs;
    gl_Position = p3d_ModelViewProjectionMatrix * p3d_Vertex;
}
"""
FRAG = """
#version 330
uniform struct { vec4 color; vec4 position; vec3 spotDirection;
                 sampler2DShadow shadowMap; mat4 shadowViewMatrix; } p3d_LightSource[1];
uniform struct { vec4 ambient; vec4 diffuse; vec3 specular; float shininess; } p3d_Material;
uniform struct { vec4 ambient; } p3d_LightModel;
uniform vec3 u_light_specular;
uniform vec2 u_cone;  // cos(outer), cos(inner): the lens is wider than the cone
in vec3 v_pos_vs;
in vec3 v_normal_vs;
in vec4 v_shadow;
out vec4 frag;
vec3 srgb(vec3 c) {
    return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}
void main() {
    vec3 n = normalize(v_normal_vs);
    vec3 l = normalize(p3d_LightSource[0].position.xyz - v_pos_vs);
    vec3 v = normalize(-v_pos_vs);
    vec3 h = normalize(l + v);
    float cone = smoothstep(u_cone.x, u_cone.y,
                            dot(-l, normalize(p3d_LightSource[0].spotDirection)));
    float lit = textureProj(p3d_LightSource[0].shadowMap, v_shadow);
    float nl = max(dot(n, l), 0.0);
    float spec = nl > 0.0 ? pow(max(dot(n, h), 0.0), p3d_Material.shininess) : 0.0;
    vec3 c = p3d_Material.ambient.rgb * p3d_LightModel.ambient.rgb
        + cone * lit * (p3d_Material.diffuse.rgb * p3d_LightSource[0].color.rgb * nl
                        + p3d_Material.specular * u_light_specular * spec);
    frag = vec4(srgb(clamp(c, 0.0, 1.0)), 1.0);
}
"""
# The light's depth pass: with a core context (gl-version 3 3) there is no fixed function, so the
# shadow camera needs a shader of its own, as panda3d-simplepbr gives it (its initial state).
DEPTH_VERT = """
#version 330
uniform mat4 p3d_ModelViewProjectionMatrix;
in vec4 p3d_Vertex;
void main() { gl_Position = p3d_ModelViewProjectionMatrix * p3d_Vertex; }
"""
DEPTH_FRAG = """
#version 330
void main() {}
"""


class PandaPeer:
    """The exported scene in a ShowBase offscreen buffer of ``size``."""

    def __init__(self, meta: dict, arrays: dict, size: tuple[int, int]):
        from panda3d.core import (
            AmbientLight,
            Geom,
            GeomNode,
            GeomTriangles,
            GeomVertexData,
            GeomVertexFormat,
            LVecBase4f,
            Mat4,
            Material,
            PerspectiveLens,
            Point3,
            Shader,
            ShaderAttrib,
            Spotlight,
            Vec3,
            loadPrcFileData,
        )

        w, h = self.size = size
        # gl-version 3 3: a core profile, as sjena's and the raw floor's contexts are.
        loadPrcFileData("", "load-display p3headlessgl\naudio-library-name null\n"
                            "sync-video false\ngl-version 3 3\n"
                            f"win-size {w} {h}\nframebuffer-srgb false\n")
        from direct.showbase.ShowBase import ShowBase

        # ShowBase's own offscreen buffer (window-type offscreen): Panda3D makes the light's
        # shadow buffer beside its host output; a buffer made without a host gets no shadow
        # buffer.
        self.base = base = ShowBase(windowType="offscreen")
        bg = meta["background"]
        # Cleared to the background's sRGB value: the shader writes sRGB-encoded colour.
        bg = [12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055 for c in bg]
        render = base.render
        # sjena is y-up, Panda3D z-up (row vectors: p' = p M): (x, y, z) -> (x, -z, y).
        root = render.attachNewNode("y_up")
        root.setMat(Mat4(1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1))
        fmt = GeomVertexFormat.getV3n3()
        for obj in meta["objects"]:
            k = obj["key"]
            pos, nrm = arrays[f"{k}_positions"], arrays[f"{k}_normals"]
            vdata = GeomVertexData(k, fmt, Geom.UHStatic)
            vdata.uncleanSetNumRows(len(pos))
            vdata.modifyArray(0).modifyHandle().copyDataFrom(
                np.ascontiguousarray(np.hstack([pos, nrm]), dtype=np.float32))
            tris = GeomTriangles(Geom.UHStatic)
            tris.setIndexType(Geom.NTUint32)
            idx = np.ascontiguousarray(arrays[f"{k}_indices"], dtype=np.uint32).reshape(-1)
            tris.modifyVertices().modifyHandle().copyDataFrom(idx)
            tris.modifyVertices().setNumRows(len(idx))
            geom = Geom(vdata)
            geom.addPrimitive(tris)
            node = GeomNode(k)
            node.addGeom(geom)
            mat = Material()
            mat.setAmbient(LVecBase4f(*obj["ambient"], 1))
            mat.setDiffuse(LVecBase4f(*obj["diffuse"], 1))
            mat.setSpecular(LVecBase4f(*obj["specular"], 1))
            mat.setShininess(obj["shininess"])
            for world in arrays[f"{k}_world"]:
                np_ = root.attachNewNode(node.makeCopy())
                np_.setMat(Mat4(*np.asarray(world, dtype=np.float64).T.reshape(-1)))
                np_.setMaterial(mat, 1)
        light = meta["light"]
        spot = Spotlight("spot")
        spot.setColor(LVecBase4f(*light["diffuse"], 1))
        spot.setSpecularColor(LVecBase4f(*light["specular"], 1))
        # The raw floor's light frustum (common.light_frustum): the same map texel size and
        # depth range.
        fov, near, far, _view = light_frustum(meta, arrays)
        lens = PerspectiveLens()
        lens.setFov(fov)
        lens.setNearFar(near, far)
        spot.setLens(lens)
        spot.setShadowCaster(True, light["map_size"], light["map_size"])
        # The shadow camera's initial state is Panda3D's (LightLensNode: front faces culled,
        # colour writes off) plus a depth-only program: a core profile has no fixed function
        # to fall back on, and without it the lit program would run in the depth pass too.
        state = spot.getInitialState().addAttrib(
            ShaderAttrib.make(Shader.make(Shader.SL_GLSL, DEPTH_VERT, DEPTH_FRAG)), 1)
        spot.setInitialState(state)
        self.spot_np = spot_np = root.attachNewNode(spot)
        p, d = np.asarray(light["position"]), np.asarray(light["direction"])
        spot_np.setPos(Point3(*p))
        spot_np.lookAt(Point3(*(p + d)), Vec3(0, 1, 0))
        render.setLight(spot_np)
        amb = AmbientLight("ambient")
        amb.setColor(LVecBase4f(*light["ambient"], 1))
        render.setLight(render.attachNewNode(amb))
        render.setShader(Shader.make(Shader.SL_GLSL, VERT, FRAG))
        render.setShaderInput("u_light_specular", Vec3(*light["specular"]))
        render.setShaderInput("u_cone", (math.cos(math.radians(light["outer_cone_deg"])),
                                         math.cos(math.radians(light["inner_cone_deg"]))))
        self.cam = cam = base.camera
        cam.reparentTo(root)
        self.cameras = meta["cameras"]
        c0 = self.cameras[0]
        vfov = c0["fov_y_deg"]
        hfov = math.degrees(2 * math.atan(math.tan(math.radians(vfov) / 2) * w / h))
        base.camLens.setFov(hfov, vfov)
        base.camLens.setNearFar(c0["near"], c0["far"])
        base.camNode.setScene(render)
        base.setBackgroundColor(*bg, 1.0)
        self._point, self._vec = Point3, Vec3

    def place(self, c: dict) -> None:
        self.cam.setPos(self._point(*c["eye"]))
        self.cam.lookAt(self._point(*c["target"]), self._vec(*c["up"]))

    def frame(self) -> np.ndarray:
        w, h = self.size
        self.base.graphicsEngine.renderFrame()
        # The documented readback of a buffer's colour into RAM.
        raw = self.base.win.getScreenshot().getRamImageAs("RGB")
        img = np.frombuffer(memoryview(raw), dtype=np.uint8).reshape(h, w, 3)
        return np.ascontiguousarray(img[::-1])  # Panda3D's first row is the bottom

    def frames(self, mode: str = "default"):
        k = 0
        while True:
            self.place(self.cameras[k % len(self.cameras)])
            yield self.frame()
            k += 1

    def shadow_depth(self) -> np.ndarray:
        """The light's shadow map as Panda3D last rendered it, (S, S) float in [0, 1], row 0
        on top (for checking that its depth pass drew the casters)."""
        gsg = self.base.win.getGsg()
        tex = self.spot_np.node().getShadowBuffer(gsg).getTexture(0)
        self.base.graphicsEngine.extractTextureData(tex, gsg)
        dtype = {1: np.uint8, 2: np.uint16, 4: np.uint32}[tex.getComponentWidth()]
        d = np.frombuffer(memoryview(tex.getRamImage()), dtype=dtype)
        s = tex.getXSize()
        return (d.reshape(s, s, -1)[..., 0] / np.iinfo(dtype).max)[::-1]


def info() -> dict:
    import panda3d
    from panda3d.core import PandaSystem

    return {"renderer": "Panda3D", "version": getattr(panda3d, "__version__", None)
            or PandaSystem.getVersionString(), "numpy": np.__version__,
            "python": sys.version.split()[0],
            "readback": "colour (H, W, 3) uint8 every frame (GraphicsOutput.getScreenshot)",
            "shadow_map": "Panda3D's own 2048 spot shadow buffer, rendered every frame"}


def main(argv=None) -> int:
    return peer_worker.main(__doc__.split("\n")[0], PandaPeer, info, argv)


if __name__ == "__main__":
    sys.exit(main())
