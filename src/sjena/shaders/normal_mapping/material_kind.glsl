// Derived flags of the kind of material (the MATERIAL_* defines of
// normal_mapping.material_defines), shared by the forward pass's two stages.

// An object-space normal map needs the normal matrix per fragment; every other kind of material
// gets by with the interpolated frame, and spares the flat mat3 between the stages.
#define OBJECT_SPACE_NORMAL_MAP (MATERIAL_NORMAL_MAP && MATERIAL_NORMAL_MAP_SPACE == NORMAL_MAP_SPACE_OBJECT)
