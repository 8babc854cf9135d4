"""Animations against the nodes and accessors they use (glTF 2.0 "Animations", Appendix C
"Animation Sampler Interpolation Modes"): each target animated once, no matrix nodes, weights
only where there are morph targets; sampler inputs are bounded SCALAR floats, outputs of the
format and count the target path and interpolation call for."""

from __future__ import annotations

from .document import State, accessor_format, extension, format_text, integer
from .hierarchy import morph_targets
from .issues import ptr

F, B, UB, S, US = 5126, 5120, 5121, 5122, 5123
_NORMALIZED = {(c, True) for c in (B, UB, S, US)}
#: path -> (accessor type, allowed (componentType, normalized)), glTF 2.0 "Animations" table
OUTPUTS = {
    "translation": ("VEC3", {(F, False)}), "scale": ("VEC3", {(F, False)}),
    "rotation": ("VEC4", {(F, False)} | _NORMALIZED),
    "weights": ("SCALAR", {(F, False)} | _NORMALIZED),
}


def _sampler(st: State, sampler: dict, p: str) -> None:
    q = ptr(p, "input")
    acc = st.obj("accessors", sampler.get("input"))
    if acc is not None:
        fmt = accessor_format(acc)
        if fmt is not None and fmt != ("SCALAR", F, False):
            st.out.error("input-format", q, f"accessor {sampler['input']} is "
                         f"{format_text(*fmt)}; animation inputs (times) are SCALAR FLOAT")
        if "min" not in acc or "max" not in acc:
            st.out.error("input-without-bounds", q, f"accessor {sampler['input']} has no min "
                         "and max; an animation input must declare both")
        _no_stride(st, acc, q)
        count = integer(acc.get("count"))
        # Appendix C, "Cubic Spline Interpolation": it interpolates between two keyframes.
        if sampler.get("interpolation") == "CUBICSPLINE" and count is not None and count < 2:
            st.out.error("too-few-keyframes", q, f"{count} keyframe(s); CUBICSPLINE "
                         "interpolation needs at least 2")
    out = st.obj("accessors", sampler.get("output"))
    if out is not None:
        _no_stride(st, out, ptr(p, "output"))


def _no_stride(st: State, acc: dict, q: str) -> None:
    view = st.obj("bufferViews", acc.get("bufferView")) if "bufferView" in acc else None
    if view is not None and "byteStride" in view:
        st.out.error("animation-stride", q, f"buffer view {acc['bufferView']} has a "
                     "byteStride; animation data is tightly packed")


def _channel(st: State, anim: dict, ch: dict, c: int, p: str, seen: dict) -> None:
    target = ch.get("target")
    if not isinstance(target, dict) or extension(target, "KHR_animation_pointer") is not None:
        return  # an animated JSON pointer: its value's type is the pointer's target's
    q = ptr(p, "target")
    path = target.get("path") if isinstance(target.get("path"), str) else None
    node_index = integer(target.get("node"))
    node = st.obj("nodes", node_index)
    mesh = st.obj("meshes", node.get("mesh")) if node is not None else None
    if node is not None and path in OUTPUTS:
        if path == "weights" and not morph_targets(mesh):
            st.out.error("weights-without-targets", q, f"animates the morph weights of node "
                         f"{node_index}, which has no mesh with morph targets")
        elif path != "weights" and "matrix" in node:
            st.out.error("animated-matrix", q, f"animates the {path} of node {node_index}, "
                         "which has a matrix; animated nodes use translation/rotation/scale")
        if path != "weights" and "skin" in node:
            st.out.note("animated-skinned-node", ptr(q, "path"), f"node {node_index} has a "
                        "skinned mesh, whose node transform is ignored")
        key = (node_index, path)
        if key in seen:
            st.out.error("target-animated-twice", seen[key], f"node {node_index}'s {path} is "
                         f"animated again by channel {c}; a target is animated once per animation")
        else:
            seen[key] = q
    samplers = anim.get("samplers")
    s = integer(ch.get("sampler"))
    if path not in OUTPUTS or not isinstance(samplers, list) or s is None or \
            not 0 <= s < len(samplers) or not isinstance(samplers[s], dict):
        return
    sampler = samplers[s]
    out = st.obj("accessors", sampler.get("output"))
    inp = st.obj("accessors", sampler.get("input"))
    if out is None:
        return
    qs = ptr(p, "sampler")
    fmt = accessor_format(out)
    kind, formats = OUTPUTS[path]
    if fmt is not None and (fmt[0] != kind or (fmt[1], fmt[2]) not in formats):
        listed = ", ".join(format_text(kind, c, n) for c, n in sorted(formats))
        st.out.error("output-format", qs, f"output accessor {sampler['output']} is "
                     f"{format_text(*fmt)}; a {path} animation takes {listed}")
        return
    frames = integer(inp.get("count")) if inp is not None else None
    values = integer(out.get("count"))
    per_frame = 1
    if path == "weights":
        per_frame = morph_targets(mesh) or 0
        if not per_frame:
            return
    if sampler.get("interpolation") == "CUBICSPLINE":
        per_frame *= 3  # in-tangent, value, out-tangent (Appendix C)
    if frames is not None and values is not None and values != frames * per_frame:
        st.out.error("output-count", qs, f"output accessor {sampler['output']} has {values} "
                     f"elements; {frames} keyframe(s) need {frames * per_frame}")


def check(st: State) -> None:
    for a, anim in st.objects("animations"):
        p = ptr("", "animations", a)
        channels = anim.get("channels")
        seen: dict = {}
        for c, ch in enumerate(channels if isinstance(channels, list) else []):
            if isinstance(ch, dict):
                _channel(st, anim, ch, c, ptr(p, "channels", c), seen)
        samplers = anim.get("samplers")
        for s, sampler in enumerate(samplers if isinstance(samplers, list) else []):
            if isinstance(sampler, dict):
                _sampler(st, sampler, ptr(p, "samplers", s))
