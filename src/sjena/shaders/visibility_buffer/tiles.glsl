// Per group, the screen tiles its pixels fall in (classify.comp fills them, shade.comp reads
// them): vb_tile_heads[group] = (tiles, tiles written so far, first entry in vb_tile_list, 0);
// an entry is a tile's (x | y << 16) in tiles.
layout(std430, binding = VB_TILE_HEADS) coherent buffer TileHeads { uvec4 vb_tile_heads[]; };
layout(std430, binding = VB_TILE_LIST) coherent buffer TileList { uint vb_tile_list[]; };
