"""Limits of what sjena accepts, in one place (the CLI's help and every check read them here)."""

#: Largest render target side accepted, pixels (the GPU's own viewport limit is checked too).
MAX_IMAGE_SIDE = 16384
#: Smallest shadow map side, texels.
MIN_SHADOW_MAP_SIZE = 16
#: Lights a frame shades (the size of the shaders' light array).
MAX_LIGHTS = 8
#: Shadow views (spot maps, cube faces, cascades) a frame holds in its atlas.
MAX_SHADOW_VIEWS = 32
#: Largest file sjena reads for a model, scene or job (a glTF buffer or .glb, an image, an OBJ):
#: a bound on the memory one file can take, past any asset sjena draws (docs/assets.md).
MAX_FILE_BYTES = 2**31
#: Largest text document parsed into a tree (glTF JSON, TOML scene and job files, MTL): their
#: parsed form takes several times their size in memory.
MAX_DOCUMENT_BYTES = 2**28
#: Deepest nesting of arrays and tables / objects in a JSON or TOML document. The parsers (and
#: anything walking their result) recurse once a level; real glTF, scene and job files nest
#: fewer than 10 levels.
MAX_NESTING_DEPTH = 64
