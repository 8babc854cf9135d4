// Derived flags of the kind of material (the MATERIAL_* defines of
// normal_mapping.material_defines), shared by the forward pass's two stages.

// Defines (the renderer passes them; the defaults, a material without maps, let the file
// compile alone): normal_mapping.material_defines and SHADER_DEFINES.
#ifndef MATERIAL_NORMAL_MAP
#define MATERIAL_NORMAL_MAP 0
#endif
#ifndef MATERIAL_NORMAL_MAP_SPACE
#define MATERIAL_NORMAL_MAP_SPACE 0
#endif
#ifndef NORMAL_MAP_SPACE_OBJECT
#define NORMAL_MAP_SPACE_OBJECT 1
#endif
// An object-space normal map needs the normal matrix per fragment; every other kind of material
// gets by with the interpolated frame, and spares the flat mat3 between the stages.
#define OBJECT_SPACE_NORMAL_MAP (MATERIAL_NORMAL_MAP && MATERIAL_NORMAL_MAP_SPACE == NORMAL_MAP_SPACE_OBJECT)
