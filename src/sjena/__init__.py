"""sjena: real-time normal mapping and shadow mapping in Python, headless, measured.

    >>> import sjena
    >>> img = sjena.render("shadows", size=(640, 480))            # (480, 640, 3) uint8
    >>> vis = sjena.render("shadows", size=(640, 480), aov="visibility")  # float32 (480, 640)

For many frames keep a :class:`Renderer`: it holds the context, programs and GPU buffers.
"""

from __future__ import annotations

from .errors import GPUError, InputError, OutputError, SjenaError
from .render.renderer import FrameStats, Renderer
from .scene import (
    Camera,
    ColorSpace,
    DirectionalLight,
    Light,
    Material,
    Mesh,
    Node,
    NormalMapConvention,
    PointLight,
    Scene,
    SpotLight,
    Texture,
)
from .scene.settings import AOV, Pipeline, RenderSettings
from .scene.shadow_settings import CascadeSettings, ShadowFilter, ShadowOverrides, ShadowSettings

__version__ = "0.1.0"

_default_renderer: Renderer | None = None


def default_renderer() -> Renderer:
    """A process-wide headless renderer, created on first use and again after it was
    released."""
    global _default_renderer
    if _default_renderer is None or _default_renderer._released:
        _default_renderer = Renderer()
    return _default_renderer


def load_scene(name_or_scene) -> Scene:
    """A built-in scene by name (see ``sjena scenes``), a scene file (``.toml``) or a model
    (``.gltf``, ``.glb``, ``.obj``; framed by a default camera and headlight) by path, or the
    scene itself."""
    if isinstance(name_or_scene, Scene):
        return name_or_scene
    from .scenes.scenefile import load_any

    return load_any(name_or_scene)[0]


def render(scene: str | Scene, size=(640, 480), aov: str | AOV = "color",
           normal_mapping: bool = True, shadows: bool = True, aov_light: int = 0,
           pipeline: str | Pipeline = "auto",
           shadow_overrides: ShadowOverrides | dict | None = None,
           aovs: tuple | list | None = None):
    """Render a scene (or a built-in scene's name) to a numpy array, or with ``aovs`` to a dict
    {AOV name: array} from one frame; see :meth:`Renderer.render`."""
    return default_renderer().render(load_scene(scene), size=size, aov=aov,
                                     normal_mapping=normal_mapping, shadows=shadows,
                                     aov_light=aov_light, pipeline=pipeline,
                                     shadow_overrides=shadow_overrides, aovs=aovs)


__all__ = [
    "AOV", "CascadeSettings", "Camera", "ColorSpace", "DirectionalLight", "FrameStats",
    "GPUError", "InputError", "Light", "Material", "Mesh", "Node", "NormalMapConvention",
    "OutputError", "Pipeline", "PointLight", "RenderSettings", "Renderer", "Scene", "ShadowFilter",
    "ShadowOverrides", "ShadowSettings", "SjenaError", "SpotLight", "Texture", "default_renderer",
    "load_scene", "render",
]
