from .model import (
    Camera,
    ColorSpace,
    DrawItem,
    Material,
    Mesh,
    Node,
    NormalMapConvention,
    Scene,
    SpotLight,
    Texture,
    Wrap,
)

__all__ = ["Camera", "ColorSpace", "DrawItem", "Material", "Mesh", "Node", "NormalMapConvention",
           "Scene", "SpotLight", "Texture", "Wrap"]
