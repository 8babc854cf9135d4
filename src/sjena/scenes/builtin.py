"""Built-in scenes: the seed lab's figures, rebuilt with exact, documented numbers."""

from __future__ import annotations

import functools
from collections.abc import Callable

from ..errors import InputError
from ..geometry.primitives import cube, plane, uv_sphere
from ..scene import transforms as tf
from ..scene.model import Camera, Falloff, Material, Node, Scene, SpotLight
from ..scene.shadow_settings import ShadowSettings
from ..textures.procedural import brick_textures, checker
from .light_scenes import lamp, sun


@functools.lru_cache(maxsize=4)
def _bricks(size: int = 512):
    # Textures are immutable in practice; sharing them lets the GPU cache upload them once.
    return brick_textures(size=size, seed=7, depth=0.03)


def _brick_material(name: str = "brick") -> Material:
    color, normal = _bricks()
    return Material(ambient=(1, 1, 1), diffuse=(0.9, 0.9, 0.9), specular=(0.35, 0.35, 0.35),
                    shininess=48.0, color_map=color, normal_map=normal, name=name)


def cubes() -> Scene:
    """The seed's figure 2.1: one 12-triangle brick cube, lit at a grazing angle so that the
    normal map's relief shows. Compare it with normal mapping off and on."""
    box = Node(cube(1.0), _brick_material(),
               transform=tf.translation((0, 0.5, 0)) @ tf.rotation((0, 1, 0), 30.0), name="cube")
    floor_color = checker(size=256, squares=8, color_a=(150, 150, 150), color_b=(90, 90, 90))
    floor = Node(plane((6.0, 6.0)), Material(diffuse=(0.7, 0.7, 0.7), specular=(0.05,) * 3,
                                             color_map=floor_color, uv_scale=(3.0, 3.0),
                                             name="floor"), name="floor",
                 casts_shadows=False)
    light = SpotLight.aimed((-2.2, 2.6, 2.4), (0.0, 0.4, 0.0), inner_cone_deg=30.0,
                            outer_cone_deg=45.0, ambient=(0.06, 0.06, 0.06),
                            diffuse=(1.0, 0.97, 0.92), specular=(0.8, 0.8, 0.8),
                            falloff=Falloff.NONE, intensity=1.0, name="key")  # seed units
    camera = Camera(eye=(1.6, 1.9, 2.6), target=(0.0, 0.45, 0.0), fov_y_deg=40.0, near=0.1,
                    far=30.0)
    return Scene([floor, box], [light], camera, name="cubes")


def shadows() -> Scene:
    """The seed's figures 3.1/3.2 with exact numbers (right-handed, +Y up, metres).

    A 20 x 20 ground quad at y = 0; five unit cubes on it (y 0..1) at x,z = (0,0), (+-2.5,0),
    (0,+-2.5); a pillar x -3.25..-2.75, y 0..3, z -3.25..-2.75; a floating slab x -4..-2,
    y 2..2.1, z 2..4; a sphere of radius 0.75 at (3, 0.75, -3). Spotlight at (-6, 6, 4) aimed at
    the origin, outer cone half-angle 40 degrees; its light size for PCSS and the soft reference:
    ``radius_m = 0.05`` (a 10 cm emitter, 8.5 m from the origin: penumbrae of a few
    centimetres, a few pixels at 1920x1080). Camera at (10, 7, 10) looking at (0, 0.5, 0),
    vertical fov 45 degrees.
    """
    ground_color = checker(size=512, squares=8, color_a=(200, 200, 200), color_b=(120, 120, 120))
    ground = Node(plane((20.0, 20.0)), Material(diffuse=(0.8, 0.8, 0.8), specular=(0.05,) * 3,
                                                color_map=ground_color, uv_scale=(5.0, 5.0),
                                                name="ground"), name="ground",
                  # The lowest surface can shadow nothing; leaving it out of the depth pass
                  # lets the light's frustum fit the real casters (docs/shadow_mapping.md,
                  # "Fitting the light's frustum").
                  casts_shadows=False)
    unit = cube(1.0)
    bricks = _brick_material()
    nodes = [ground]
    for x, z in ((0, 0), (2.5, 0), (-2.5, 0), (0, 2.5), (0, -2.5)):
        nodes.append(Node(unit, bricks, tf.translation((x, 0.5, z)), name=f"cube_{x}_{z}"))
    stone = Material(diffuse=(0.75, 0.72, 0.68), specular=(0.1,) * 3, shininess=16.0,
                     name="stone")
    nodes.append(Node(unit, stone, tf.translation((-3.0, 1.5, -3.0)) @ tf.scaling((0.5, 3, 0.5)),
                      name="pillar"))
    nodes.append(Node(unit, stone, tf.translation((-3.0, 2.05, 3.0)) @ tf.scaling((2, 0.1, 2)),
                      name="slab"))
    nodes.append(Node(uv_sphere(0.75, segments=96, rings=48),
                      Material(diffuse=(0.7, 0.25, 0.2), specular=(0.6,) * 3, shininess=64.0,
                               name="red"), tf.translation((3.0, 0.75, -3.0)), name="sphere"))
    light = SpotLight.aimed((-6.0, 6.0, 4.0), (0.0, 0.0, 0.0), inner_cone_deg=32.0,
                            outer_cone_deg=40.0, ambient=(0.1, 0.1, 0.1), diffuse=(1.0,) * 3,
                            specular=(1.0,) * 3, shadow=ShadowSettings(), radius_m=0.05,
                            falloff=Falloff.NONE, intensity=1.0, name="spot")  # seed units
    camera = Camera(eye=(10.0, 7.0, 10.0), target=(0.0, 0.5, 0.0), fov_y_deg=45.0, near=0.1,
                    far=100.0)
    return Scene(nodes, [light], camera, name="shadows")


#: name -> (factory, one-line description)
BUILTIN: dict[str, tuple[Callable[[], Scene], str]] = {
    "cubes": (cubes, "the seed's figure 2.1: a 12-triangle brick cube for normal mapping"),
    "shadows": (shadows, "the seed's figures 3.1/3.2: cubes, pillar, slab, sphere, spotlight"),
    "sun": (sun, "low sun over a 200 m field of 320 boxes, pillars, walls (directional light)"),
    "lamp": (lamp, "a bulb inside a closed 8 x 3 x 6 m room: shadows on every wall (point light)"),
}


def load(name: str) -> Scene:
    """A fresh built-in scene by name."""
    entry = BUILTIN.get(name)
    if entry is None:
        raise InputError(f"unknown scene {name!r}: built-in scenes are "
                         f"{', '.join(sorted(BUILTIN))} (see `sjena scenes`)")
    return entry[0]()
