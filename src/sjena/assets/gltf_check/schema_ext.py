"""The extension objects sjena's checks know: for each extension, which object types it may
extend and the properties of its objects, from the extensions' specifications (their READMEs
and JSON schema in the Khronos glTF repository). An extension not listed here is not checked
beyond being declared in ``extensionsUsed``."""

from __future__ import annotations

import math

from .schema import INDEX, NAME, UNIT, Arr, Bool, Map, Num, Obj, Ref, Schema, Str, _schemas

_TEX = Obj("textureInfo")
_NORMAL_TEX = Obj("material.normalTextureInfo")
_HALF_PI = math.pi / 2
LIGHTS = ("extensions", "KHR_lights_punctual", "lights")
VARIANTS = ("extensions", "KHR_materials_variants", "variants")


def _material(name: str, *props: tuple[str, object]) -> Schema:
    return Schema(name, tuple(props))  # type: ignore[arg-type]


EXTENSION_SCHEMAS = _schemas(
    # KHR_lights_punctual: the lights at the top level, one per node
    Schema("KHR_lights_punctual", (("lights", Arr(Obj("KHR_lights_punctual.light"))),),
           required=("lights",)),
    Schema("KHR_lights_punctual.light", (
        ("color", Arr(UNIT, 3, 3)),
        ("intensity", Num(minimum=0.0)),
        ("spot", Obj("KHR_lights_punctual.spot")),
        ("type", Str(known=("directional", "point", "spot"))),
        ("range", Num(minimum=0.0, exclusive_min=True)),
        NAME,
    ), required=("type",)),
    Schema("KHR_lights_punctual.spot", (
        ("innerConeAngle", Num(minimum=0.0, maximum=_HALF_PI, exclusive_max=True)),
        ("outerConeAngle", Num(minimum=0.0, maximum=_HALF_PI, exclusive_min=True)),
    )),
    Schema("KHR_lights_punctual.node", (("light", Ref(LIGHTS, "light")),),
           required=("light",)),
    # KHR_materials_variants: named variants at the top level, mappings per primitive
    Schema("KHR_materials_variants", (
        ("variants", Arr(Obj("KHR_materials_variants.variant"))),), required=("variants",)),
    Schema("KHR_materials_variants.variant", (NAME,), required=("name",)),
    Schema("KHR_materials_variants.primitive", (
        ("mappings", Arr(Obj("KHR_materials_variants.mapping"))),), required=("mappings",)),
    Schema("KHR_materials_variants.mapping", (
        ("variants", Arr(Ref(VARIANTS, "variant"), unique=True)),
        ("material", Ref(("materials",), "material")),
        NAME,
    ), required=("variants", "material")),
    # textures and texture infos
    Schema("KHR_texture_transform", (
        ("offset", Arr(Num(), 2, 2)), ("rotation", Num()), ("scale", Arr(Num(), 2, 2)),
        ("texCoord", INDEX),
    )),
    Schema("KHR_texture_basisu", (("source", Ref(("images",), "image")),)),
    Schema("EXT_texture_webp", (("source", Ref(("images",), "image")),)),
    # animation and nodes
    Schema("KHR_animation_pointer", (("pointer", Str(pattern=r"/.*")),),
           required=("pointer",)),
    Schema("KHR_node_visibility", (("visible", Bool()),)),
    # geometry compression
    Schema("KHR_draco_mesh_compression", (
        ("bufferView", Ref(("bufferViews",), "buffer view")),
        ("attributes", Map(INDEX)),
    ), required=("bufferView", "attributes")),
    Schema("EXT_meshopt_compression.buffer", (("fallback", Bool()),)),
    Schema("EXT_meshopt_compression.bufferView", (
        ("buffer", Ref(("buffers",), "buffer")),
        ("byteOffset", INDEX),
        ("byteLength", Num(integer=True, minimum=1)),
        ("byteStride", Num(integer=True, minimum=2, maximum=256)),
        ("count", Num(integer=True, minimum=1)),
        ("mode", Str(known=("ATTRIBUTES", "TRIANGLES", "INDICES"))),
        ("filter", Str(known=("NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL"))),
    ), required=("buffer", "byteLength", "byteStride", "count", "mode")),
    # materials
    _material("KHR_materials_anisotropy", ("anisotropyStrength", UNIT),
              ("anisotropyRotation", Num()), ("anisotropyTexture", _TEX)),
    _material("KHR_materials_clearcoat", ("clearcoatFactor", UNIT), ("clearcoatTexture", _TEX),
              ("clearcoatRoughnessFactor", UNIT), ("clearcoatRoughnessTexture", _TEX),
              ("clearcoatNormalTexture", _NORMAL_TEX)),
    _material("KHR_materials_diffuse_transmission", ("diffuseTransmissionFactor", UNIT),
              ("diffuseTransmissionTexture", _TEX),
              ("diffuseTransmissionColorFactor", Arr(UNIT, 3, 3)),
              ("diffuseTransmissionColorTexture", _TEX)),
    _material("KHR_materials_dispersion", ("dispersion", Num(minimum=0.0))),
    _material("KHR_materials_emissive_strength", ("emissiveStrength", Num(minimum=0.0))),
    _material("KHR_materials_ior", ("ior", Num(minimum=0.0))),
    _material("KHR_materials_iridescence", ("iridescenceFactor", UNIT),
              ("iridescenceTexture", _TEX), ("iridescenceIor", Num(minimum=1.0)),
              ("iridescenceThicknessMinimum", Num(minimum=0.0)),
              ("iridescenceThicknessMaximum", Num(minimum=0.0)),
              ("iridescenceThicknessTexture", _TEX)),
    _material("KHR_materials_pbrSpecularGlossiness", ("diffuseFactor", Arr(UNIT, 4, 4)),
              ("diffuseTexture", _TEX), ("specularFactor", Arr(UNIT, 3, 3)),
              ("glossinessFactor", UNIT), ("specularGlossinessTexture", _TEX)),
    _material("KHR_materials_sheen", ("sheenColorFactor", Arr(UNIT, 3, 3)),
              ("sheenColorTexture", _TEX), ("sheenRoughnessFactor", UNIT),
              ("sheenRoughnessTexture", _TEX)),
    _material("KHR_materials_specular", ("specularFactor", UNIT), ("specularTexture", _TEX),
              ("specularColorFactor", Arr(Num(minimum=0.0), 3, 3)),
              ("specularColorTexture", _TEX)),
    _material("KHR_materials_transmission", ("transmissionFactor", UNIT),
              ("transmissionTexture", _TEX)),
    _material("KHR_materials_unlit"),
    _material("KHR_materials_volume", ("thicknessFactor", Num(minimum=0.0)),
              ("thicknessTexture", _TEX),
              ("attenuationDistance", Num(minimum=0.0, exclusive_min=True)),
              ("attenuationColor", Arr(UNIT, 3, 3))),
)

_MATERIAL_EXTENSIONS = (
    "KHR_materials_anisotropy", "KHR_materials_clearcoat", "KHR_materials_diffuse_transmission",
    "KHR_materials_dispersion", "KHR_materials_emissive_strength", "KHR_materials_ior",
    "KHR_materials_iridescence", "KHR_materials_pbrSpecularGlossiness", "KHR_materials_sheen",
    "KHR_materials_specular", "KHR_materials_transmission", "KHR_materials_unlit",
    "KHR_materials_volume")

#: extension -> {object type it extends: schema of its object there}. An extension with no
#: entries (KHR_mesh_quantization) changes rules only and has no objects of its own.
PLACES: dict[str, dict[str, str]] = {
    "KHR_lights_punctual": {"glTF": "KHR_lights_punctual", "node": "KHR_lights_punctual.node"},
    "KHR_materials_variants": {"glTF": "KHR_materials_variants",
                               "mesh.primitive": "KHR_materials_variants.primitive"},
    "KHR_texture_transform": {"textureInfo": "KHR_texture_transform"},
    "KHR_texture_basisu": {"texture": "KHR_texture_basisu"},
    "EXT_texture_webp": {"texture": "EXT_texture_webp"},
    "KHR_animation_pointer": {"animation.channel.target": "KHR_animation_pointer"},
    "KHR_node_visibility": {"node": "KHR_node_visibility"},
    "KHR_draco_mesh_compression": {"mesh.primitive": "KHR_draco_mesh_compression"},
    "EXT_meshopt_compression": {"buffer": "EXT_meshopt_compression.buffer",
                                "bufferView": "EXT_meshopt_compression.bufferView"},
    "KHR_mesh_quantization": {},
    **{name: {"material": name} for name in _MATERIAL_EXTENSIONS},
}

#: Extensions whose files cannot be read without them, so they must be in extensionsRequired
#: (KHR_mesh_quantization README: "files that use the extension must specify it in
#: extensionsRequired array - the extension is not optional").
ALWAYS_REQUIRED = frozenset({"KHR_mesh_quantization"})
