// Per group, the screen tiles its pixels fall in (classify.comp fills them, shade.comp reads
// them), vb_groups[g].tiles of them from vb_groups[g].first_tile on; an entry is a tile's
// (x | y << 16) in tiles.
#include "groups.glsl"
// Defines (render/visibility_buffer.py's SHADER_DEFINES; the renderer passes it, the default
// lets the file compile alone):
#ifndef VB_TILE_LIST
#define VB_TILE_LIST 6
#endif
layout(std430, binding = VB_TILE_LIST) buffer TileList { uint vb_tile_list[]; };
