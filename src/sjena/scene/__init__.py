from .model import (
    Camera,
    ColorSpace,
    DirectionalLight,
    DrawItem,
    Light,
    Material,
    Mesh,
    Node,
    NormalMapConvention,
    PointLight,
    Scene,
    SpotLight,
    Texture,
    Wrap,
)

__all__ = ["Camera", "ColorSpace", "DirectionalLight", "DrawItem", "Light", "Material", "Mesh",
           "Node", "NormalMapConvention", "PointLight", "Scene", "SpotLight", "Texture", "Wrap"]
