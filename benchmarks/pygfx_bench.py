"""pygfx on the scene that ``common.export_scene`` wrote, as a ``peers.py`` worker.

Runs in pygfx's own environment (made by benchmarks/peers_setup.sh), never in sjena's: it
imports only numpy, pygfx (wgpu, here on Mesa's lavapipe Vulkan driver), rendercanvas, Pillow
and the stdlib-and-numpy helpers ``common`` and ``peer_worker``. rendercanvas's offscreen
canvas of the image's size: ``canvas.draw()`` renders and returns the frame as an (H, W, 4)
uint8 numpy array, row 0 on top. The scene: the same meshes and world transforms as Meshes with
``MeshPhongMaterial`` (diffuse, specular, shininess), a ``SpotLight`` with ``cast_shadow=True``
(its map re-rendered every frame, as pygfx does), the ambient term as each material's
emissive colour, the same cameras. The
renderer at one internal pixel per output pixel and no post-process anti-aliasing (pygfx's
defaults are 2x2 supersampling and DDAA, four times the pixels and a filter pass the others
do not pay). Standalone (one JSON line; ``--png`` writes the first camera's frame)::

    python pygfx_bench.py SCENE.json [--size 640x480] [--budget-s 3] [--png out.png]
    python pygfx_bench.py SCENE.json --serve      # the peers.py protocol (peer_worker.py)
"""

from __future__ import annotations

import math
import sys

import numpy as np

import peer_worker


def use_map_size(size: int) -> None:
    """Make pygfx's light render state allocate ``size`` x ``size`` shadow maps.

    pygfx 0.17 fixes every shadow map at 1024 x 1024 (``LightRenderState.shadow_map_size``, set
    in its constructor with the comment that it could be made configurable) and has no public
    setting for it; the other peers all draw 2048 maps. The size is read only when the state
    allocates its depth textures (``_setup_light_resources``), so setting it just before that
    call is the whole change: the depth pass renders into whatever view it is given, and the
    shader's PCF offsets are in texels (``textureSampleCompareLevel`` offsets)."""
    from pygfx.renderers.wgpu.engine import renderstate

    cls = renderstate.LightRenderState
    original = cls._setup_light_resources

    def setup(self):
        self.shadow_map_size = (size, size)
        original(self)

    cls._setup_light_resources = setup


class PygfxPeer:
    """The exported scene on an offscreen canvas of ``size``."""

    def __init__(self, meta: dict, arrays: dict, size: tuple[int, int]):
        import pygfx as gfx
        from rendercanvas.offscreen import RenderCanvas

        w, h = self.size = size
        light = meta["light"]
        use_map_size(int(light["map_size"]))
        light_ambient = np.asarray(light["ambient"])
        self.canvas = RenderCanvas(size=(w, h), pixel_ratio=1)
        self.renderer = gfx.WgpuRenderer(self.canvas, pixel_scale=1, ppaa="none")
        scene = self.scene = gfx.Scene()
        # pygfx takes colours as sRGB and shades in linear light: sjena's values are linear.
        srgb = gfx.Color.from_physical
        scene.add(gfx.Background.from_color(srgb(*meta["background"])))
        for obj in meta["objects"]:
            k = obj["key"]
            geometry = gfx.Geometry(
                positions=np.ascontiguousarray(arrays[f"{k}_positions"], dtype=np.float32),
                normals=np.ascontiguousarray(arrays[f"{k}_normals"], dtype=np.float32),
                indices=np.ascontiguousarray(arrays[f"{k}_indices"], dtype=np.uint32)
                .reshape(-1, 3))
            # The ambient term as sjena and the raw floor shade it (material ambient x light
            # ambient, not scaled by the diffuse colour) is a constant per material: pygfx
            # adds the emissive colour as it is, where its AmbientLight would be multiplied by
            # the diffuse colour / pi.
            ambient = np.asarray(obj["ambient"]) * light_ambient
            material = gfx.MeshPhongMaterial(color=srgb(*obj["diffuse"]),
                                             specular=srgb(*obj["specular"]),
                                             shininess=obj["shininess"],
                                             emissive=srgb(*ambient))
            material.emissive_intensity = 1.0  # documented default; 0.17 leaves it at 0
            for world in arrays[f"{k}_world"]:
                mesh = gfx.Mesh(geometry, material)
                mesh.local.matrix = np.asarray(world, dtype=np.float64)
                mesh.cast_shadow = bool(obj["casts_shadows"])
                mesh.receive_shadow = True
                scene.add(mesh)
        # pygfx's Phong diffuse is irradiance x colour / pi (Lambert's normalisation): an
        # intensity of pi gives sjena's diffuse (light x material x cos).
        p, d = np.asarray(light["position"]), np.asarray(light["direction"])
        outer, inner = light["outer_cone_deg"], light["inner_cone_deg"]
        spot = gfx.SpotLight(color=srgb(*light["diffuse"]), intensity=math.pi,
                             cast_shadow=True, decay=0, angle=math.radians(outer),
                             penumbra=1.0 - inner / outer)
        spot.local.position = p
        spot.target.local.position = p + d
        scene.add(spot)
        # pygfx's fov is neither the vertical nor the horizontal angle: its reference size is
        # 2 near tan(fov / 2), split between width and height as 2 / (1 + aspect) of it for the
        # height. This fov gives the export's vertical angle at this aspect.
        self.cameras = meta["cameras"]
        c0 = self.cameras[0]
        aspect = w / h
        fov = 2 * math.degrees(math.atan(math.tan(math.radians(c0["fov_y_deg"]) / 2)
                                         * (1 + aspect) / 2))
        self.camera = gfx.PerspectiveCamera(fov, aspect, depth_range=(c0["near"], c0["far"]))
        self.canvas.request_draw(lambda: self.renderer.render(self.scene, self.camera))

    def place(self, c: dict) -> None:
        self.camera.local.position = c["eye"]
        self.camera.look_at(c["target"])

    def frames(self, mode: str = "default"):
        k = 0
        while True:
            self.place(self.cameras[k % len(self.cameras)])
            yield np.asarray(self.canvas.draw())
            k += 1


def info() -> dict:
    import pygfx
    import wgpu

    try:
        adapter = wgpu.gpu.request_adapter_sync().info
        device = f"{adapter.get('device', '?')} ({adapter.get('backend_type', '?')})"
    except Exception as exc:  # informational only
        device = f"unknown ({exc})"
    return {"renderer": "pygfx", "version": pygfx.__version__, "wgpu": wgpu.__version__,
            "numpy": np.__version__, "python": sys.version.split()[0], "gpu": device,
            "readback": "colour (H, W, 4) uint8 every frame (offscreen canvas.draw())",
            "shadow_map": "pygfx's spot shadow map at 2048 (use_map_size), rendered every "
                          "frame; 17-tap PCF"}


def main(argv=None) -> int:
    return peer_worker.main(__doc__.split("\n")[0], PygfxPeer, info, argv)


if __name__ == "__main__":
    sys.exit(main())
