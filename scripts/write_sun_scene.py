"""Write src/sjena/scenes/sun.toml from the built-in ``sun`` scene.

The sun scene places 320 objects with a seeded random layout (sjena/scene/light_scenes.py); a
scene file cannot run that code, so it lists the resulting instance matrices. Run this after
changing the layout: ``python scripts/write_sun_scene.py``. tests/scenes/test_scenefile.py
checks that the file renders exactly as the built-in.
"""

from pathlib import Path

from sjena.scenes.light_scenes import SUN_GROUND, sun, sun_direction

HEADER = f'''# The built-in scene "sun" (sjena/scene/light_scenes.py) as a scene file: a low sun
# over a 200 m field of 320 boxes, pillars and walls. `sjena render sun.toml` renders the same
# image as `sjena render sun`. The instance matrices below are written by
# scripts/write_sun_scene.py.
format = 1

[scene]
name = "sun"
background = [0.35, 0.45, 0.6]

[camera]
eye = [0.0, 1.7, 30.0]
target = [12.0, 1.0, -50.0]
fov_y_deg = 55.0
near = 0.1
far = 300.0

[textures.ground]
type = "checker"
size = 512
squares = 8
color_a = [185, 185, 175]
color_b = [125, 130, 115]

[materials.field]
diffuse = [0.75, 0.75, 0.72]
specular = [0.03, 0.03, 0.03]
color_map = "ground"
uv_scale = [{SUN_GROUND / 16.0!r}, {SUN_GROUND / 16.0!r}]

[materials.concrete]
diffuse = [0.72, 0.7, 0.66]
specular = [0.08, 0.08, 0.08]
shininess = 12.0

[materials.sandstone]
diffuse = [0.8, 0.62, 0.45]
specular = [0.1, 0.1, 0.1]
shininess = 16.0

[materials.slate]
diffuse = [0.45, 0.5, 0.58]
specular = [0.15, 0.15, 0.15]
shininess = 24.0

[[lights]]
type = "directional"
name = "sun"
direction = [{", ".join(repr(x) for x in sun_direction())}]
angular_radius_deg = 0.27
ambient = [0.12, 0.13, 0.15]
diffuse = [1.0, 0.96, 0.88]
specular = [0.9, 0.9, 0.85]

[[objects]]
name = "ground"
mesh = {{ type = "plane", size = [{SUN_GROUND!r}, {SUN_GROUND!r}] }}
material = "field"
casts_shadows = false
'''


def main() -> None:
    scene = sun()
    parts = [HEADER]
    for node in scene.nodes[1:]:
        parts.append(f'\n[[objects]]\nname = "{node.name}"\nmesh = {{ type = "cube", '
                     f'size = 1.0 }}\nmaterial = "{node.material.name}"\ninstances = [\n')
        for m in node.instances:
            rows = ", ".join("[" + ", ".join(repr(float(x)) for x in row) + "]" for row in m)
            parts.append(f"    {{ matrix = [{rows}] }},\n")
        parts.append("]\n")
    out = Path(__file__).resolve().parent.parent / "src/sjena/scenes/sun.toml"
    out.write_text("".join(parts), encoding="utf-8")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
