"""Rules of extension objects that relate their own properties, or an extension object to the
object it extends, from each extension's specification (README in the Khronos glTF
repository). Same form as :mod:`.rules`."""

from __future__ import annotations

import math

from .document import State, extension, number, numbers
from .issues import at, ptr
from .rules import Rule

#: Material extensions that KHR_materials_unlit and KHR_materials_pbrSpecularGlossiness
#: exclude: each of their READMEs says it "must not be used on a material that also uses"
#: those two.
_PBR_EXTENSIONS = ("KHR_materials_anisotropy", "KHR_materials_clearcoat",
                   "KHR_materials_dispersion", "KHR_materials_emissive_strength",
                   "KHR_materials_ior", "KHR_materials_iridescence", "KHR_materials_sheen",
                   "KHR_materials_specular", "KHR_materials_transmission",
                   "KHR_materials_volume", "KHR_materials_diffuse_transmission")


def light(st: State, obj: dict, p: str) -> None:
    kind = obj.get("type")
    if kind == "spot" and "spot" not in obj:
        st.out.error("missing-property", at(p), "a light of type 'spot' needs its 'spot' "
                     "object")
    elif kind in ("directional", "point") and "spot" in obj:
        st.out.note("ignored-property", ptr(p, "spot"), f"ignored: a {kind} light has no cone")
    if kind == "directional" and "range" in obj:
        st.out.note("ignored-property", ptr(p, "range"), "ignored: a directional light has no "
                    "range")


def spot(st: State, obj: dict, p: str) -> None:
    # KHR_lights_punctual README, "Spot": innerConeAngle < outerConeAngle, defaults 0, pi/4.
    inner = number(obj.get("innerConeAngle", 0.0))
    outer = number(obj.get("outerConeAngle", math.pi / 4))
    if inner is not None and outer is not None and inner >= outer:
        st.out.error("cone-angles", ptr(p, "outerConeAngle"), f"outerConeAngle {outer:g} is "
                     f"not greater than innerConeAngle {inner:g}")


def light_node(st: State, obj: dict, p: str) -> None:
    if st.root_extension("KHR_lights_punctual") is None:
        st.out.error("needs-root-extension", at(p), "a node's light refers to the top-level "
                     "KHR_lights_punctual object, which the document lacks")


def variant_mapping(st: State, obj: dict, p: str) -> None:
    if st.root_extension("KHR_materials_variants") is None:
        st.out.error("needs-root-extension", at(p), "the mapping refers to variants of the "
                     "top-level KHR_materials_variants object, which the document lacks")


def variant_primitive(st: State, obj: dict, p: str) -> None:
    # KHR_materials_variants README: "Across the entire mappings array, each variant index
    # must be used no more than one time."
    seen: dict[int, int] = {}
    mappings = obj.get("mappings")
    for m, mapping in enumerate(mappings if isinstance(mappings, list) else []):
        variants = mapping.get("variants") if isinstance(mapping, dict) else None
        for k, v in enumerate(variants if isinstance(variants, list) else []):
            if isinstance(v, int) and not isinstance(v, bool):
                if v in seen and seen[v] != m:
                    st.out.error("variant-repeated", ptr(p, "mappings", m, "variants", k),
                                 f"variant {v} already has a material in mapping {seen[v]}")
                seen.setdefault(v, m)


def channel_target(st: State, obj: dict, p: str) -> None:
    # KHR_animation_pointer README: path is "pointer" and node is not set.
    if extension(obj, "KHR_animation_pointer") is None:
        return
    q = ptr(p, "extensions", "KHR_animation_pointer")
    if obj.get("path") != "pointer":
        st.out.error("pointer-needs-path", q, "a channel animated through "
                     "KHR_animation_pointer has target.path \"pointer\"")
    if "node" in obj:
        st.out.error("pointer-with-node", q, "a channel animated through "
                     "KHR_animation_pointer has no target.node")


def material(st: State, obj: dict, p: str) -> None:
    exts = obj.get("extensions")
    if not isinstance(exts, dict):
        return
    for exclusive in ("KHR_materials_unlit", "KHR_materials_pbrSpecularGlossiness"):
        if exclusive in exts:
            for other in exts:
                if other in _PBR_EXTENSIONS or (other != exclusive and other in
                                                ("KHR_materials_unlit",
                                                 "KHR_materials_pbrSpecularGlossiness")):
                    st.out.note("extension-conflict", ptr(p, "extensions", exclusive),
                                f"{other} is not used together with {exclusive}")
                    break
    strength = extension(obj, "KHR_materials_emissive_strength")
    emissive = numbers(obj.get("emissiveFactor", [0, 0, 0]), 3)
    if strength is not None and emissive is not None and not any(emissive):
        st.out.note("strength-without-emission",
                    ptr(p, "extensions", "KHR_materials_emissive_strength"),
                    "has no effect: the material's emissiveFactor is zero")
    if extension(obj, "KHR_materials_volume") is not None and \
            extension(obj, "KHR_materials_transmission") is None and \
            extension(obj, "KHR_materials_diffuse_transmission") is None:
        st.out.note("volume-without-transmission", ptr(p, "extensions", "KHR_materials_volume"),
                    "has no effect without KHR_materials_transmission")
    if extension(obj, "KHR_materials_dispersion") is not None and \
            extension(obj, "KHR_materials_volume") is None:
        st.out.note("dispersion-without-volume", ptr(p, "extensions", "KHR_materials_dispersion"),
                    "has no effect without KHR_materials_volume")


def ior(st: State, obj: dict, p: str) -> None:
    # KHR_materials_ior schema: ior is 0 (the infinite-IOR mode) or at least 1.
    value = number(obj.get("ior"))
    if value is not None and 0 < value < 1:
        st.out.error("out-of-range", ptr(p, "ior"), f"{value:g} is out of range (expected 0, "
                     "or >= 1)")


RULES: dict[str, tuple[Rule, ...]] = {
    "KHR_lights_punctual.light": (light,), "KHR_lights_punctual.spot": (spot,),
    "KHR_lights_punctual.node": (light_node,),
    "KHR_materials_variants.mapping": (variant_mapping,),
    "KHR_materials_variants.primitive": (variant_primitive,),
    "animation.channel.target": (channel_target,), "material": (material,),
    "KHR_materials_ior": (ior,),
}
