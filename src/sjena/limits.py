"""Limits of what sjena accepts, in one place (the CLI's help and every check read them here)."""

#: Largest render target side accepted, pixels (the GPU's own viewport limit is checked too).
MAX_IMAGE_SIDE = 16384
#: Smallest shadow map side, texels.
MIN_SHADOW_MAP_SIZE = 16
#: Lights a frame shades (the size of the shaders' light array).
MAX_LIGHTS = 8
#: Shadow views (spot maps, cube faces, cascades) a frame holds in its atlas.
MAX_SHADOW_VIEWS = 32
