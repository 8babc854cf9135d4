// Derived flags of the kind of material (the MATERIAL_* defines of
// normal_mapping.material_defines), shared by the forward pass's two stages.

// An object-space normal map needs the normal matrix per fragment; every other kind of material
// gets by with the interpolated frame, and spares the flat mat3 between the stages.
#define OBJECT_SPACE_NORMAL_MAP (MATERIAL_NORMAL_MAP && MATERIAL_NORMAL_MAP_SPACE == NORMAL_MAP_SPACE_OBJECT)

// The shading model (MATERIAL_MODEL_* from normal_mapping.MODEL_DEFINES): Blinn-Phong unless the
// kind of material says otherwise.
#ifndef MATERIAL_MODEL_BLINN_PHONG
#define MATERIAL_MODEL_BLINN_PHONG 0
#define MATERIAL_MODEL_PBR 1
#endif
#ifndef MATERIAL_MODEL
#define MATERIAL_MODEL MATERIAL_MODEL_BLINN_PHONG
#endif
