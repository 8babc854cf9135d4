"""Run sjena's glTF importer over the Khronos glTF-Validator's test suite (372 models, each with
the validator's expected ``.report.json`` beside it) and print how sjena agrees.

For each model: a valid one (no errors in its report) must load, or be refused only for having
nothing to draw; an invalid one must be refused with one line. The line "names the pointer"
when it names the place of the report's first error: its JSON pointer, or its byte offset in
a GLB container (a whole-document error, pointer "", counts when the problem agrees). The
problem agrees when sjena's first error, mapped to the validator's issue codes by the table
below, is the report's first error's code. The table is this script's, for measuring only:
sjena's own identifiers are its own.

    python scripts/gltf_validator_suite.py [SUITE_DIR] [--list]
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

DEFAULT = Path(__file__).resolve().parents[1] / ".." / "shared" / "assets" / "gltf-validator"

#: sjena's identifier -> the glTF-Validator's issue code for the same problem
VALIDATOR_CODES = {
    "json-bom": "INVALID_JSON", "json-syntax": "INVALID_JSON", "json-not-utf8": "INVALID_JSON",
    "json-not-object": "TYPE_MISMATCH",
    "glb-header-truncated": "GLB_UNEXPECTED_END_OF_HEADER", "glb-magic": "GLB_INVALID_MAGIC",
    "glb-version": "GLB_INVALID_VERSION", "glb-length-too-small": "GLB_LENGTH_TOO_SMALL",
    "glb-chunk-header-truncated": "GLB_UNEXPECTED_END_OF_CHUNK_HEADER",
    "glb-chunk-truncated": "GLB_UNEXPECTED_END_OF_CHUNK_DATA",
    "glb-chunk-past-length": "GLB_CHUNK_TOO_BIG",
    "glb-chunk-unaligned": "GLB_CHUNK_LENGTH_UNALIGNED",
    "glb-first-chunk-not-json": "GLB_UNEXPECTED_FIRST_CHUNK",
    "glb-duplicate-chunk": "GLB_DUPLICATE_CHUNK", "glb-empty-chunk": "GLB_EMPTY_CHUNK",
    "glb-bin-not-second": "GLB_UNEXPECTED_BIN_CHUNK", "glb-length-mismatch": "GLB_LENGTH_MISMATCH",
    "missing-property": "UNDEFINED_PROPERTY", "one-of": "ONE_OF_MISMATCH",
    "camera-both-projections": "ONE_OF_MISMATCH", "needs-property": "UNSATISFIED_DEPENDENCY",
    "needs-root-extension": "UNSATISFIED_DEPENDENCY", "wrong-type": "TYPE_MISMATCH",
    "empty": "EMPTY_ENTITY", "out-of-range": "VALUE_NOT_IN_RANGE",
    "not-multiple": "VALUE_MULTIPLE_OF", "bad-syntax": "PATTERN_MISMATCH",
    "duplicate": "DUPLICATE_ELEMENTS", "undeclared-extension": "UNDECLARED_EXTENSION",
    "misplaced-extension": "UNEXPECTED_EXTENSION_OBJECT",
    "extension-not-required": "NON_REQUIRED_EXTENSION",
    "required-not-used": "UNUSED_EXTENSION_REQUIRED",
    "unsupported-version": "UNKNOWN_ASSET_MAJOR_VERSION",
    "min-version-above-version": "ASSET_MIN_VERSION_GREATER_THAN_VERSION",
    "normalized-not-allowed": "ACCESSOR_NORMALIZED_INVALID",
    "offset-unaligned": "ACCESSOR_OFFSET_ALIGNMENT",
    "matrix-unaligned": "ACCESSOR_MATRIX_ALIGNMENT",
    "sparse-count": "ACCESSOR_SPARSE_COUNT_OUT_OF_RANGE", "bad-uri": "INVALID_URI",
    "buffer-data-uri-type": "BUFFER_DATA_URI_MIME_TYPE_INVALID",
    "image-data-uri-type": "INVALID_URI", "image-type-mismatch": "IMAGE_MIME_TYPE_INVALID",
    "stride-past-length": "BUFFER_VIEW_TOO_BIG_BYTE_STRIDE",
    "stride-not-allowed": "BUFFER_VIEW_INVALID_BYTE_STRIDE",
    "zfar-not-beyond-znear": "CAMERA_ZFAR_LEQUAL_ZNEAR",
    "zero-magnification": "CAMERA_XMAG_YMAG_ZERO",
    "target-count-mismatch": "MESH_PRIMITIVES_UNEQUAL_TARGETS_COUNT",
    "weights-count": "MESH_INVALID_WEIGHTS_COUNT",
    "bad-attribute-name": "MESH_PRIMITIVE_INVALID_ATTRIBUTE",
    "attribute-sets-gap": "MESH_PRIMITIVE_INDEXED_SEMANTIC_CONTINUITY",
    "joints-weights-sets": "MESH_PRIMITIVE_JOINTS_WEIGHTS_MISMATCH",
    "target-without-base": "MESH_PRIMITIVE_MORPH_TARGET_NO_BASE_ACCESSOR",
    "matrix-and-trs": "NODE_MATRIX_TRS", "matrix-not-trs": "NODE_MATRIX_NON_TRS",
    "rotation-not-unit": "ROTATION_NON_UNIT",
    "cone-angles": "KHR_LIGHTS_PUNCTUAL_LIGHT_SPOT_ANGLES",
    "variant-repeated": "KHR_MATERIALS_VARIANTS_NON_UNIQUE_VARIANT",
    "pointer-needs-path": "KHR_ANIMATION_POINTER_ANIMATION_CHANNEL_TARGET_PATH",
    "pointer-with-node": "KHR_ANIMATION_POINTER_ANIMATION_CHANNEL_TARGET_NODE",
    "bad-reference": "UNRESOLVED_REFERENCE", "view-past-buffer": "BUFFER_VIEW_TOO_LONG",
    "stride-too-small": "ACCESSOR_SMALL_BYTESTRIDE",
    "offset-unaligned-in-buffer": "ACCESSOR_TOTAL_OFFSET_ALIGNMENT",
    "accessor-too-long": "ACCESSOR_TOO_LONG", "view-mixed-use": "BUFFER_VIEW_TARGET_OVERRIDE",
    "attribute-format": "MESH_PRIMITIVE_ATTRIBUTES_ACCESSOR_INVALID_FORMAT",
    "custom-attribute-uint": "MESH_PRIMITIVE_ATTRIBUTES_ACCESSOR_UNSIGNED_INT",
    "position-without-bounds": "MESH_PRIMITIVE_POSITION_ACCESSOR_WITHOUT_BOUNDS",
    "attribute-count": "MESH_PRIMITIVE_UNEQUAL_ACCESSOR_COUNT",
    "target-attribute-count": "MESH_PRIMITIVE_MORPH_TARGET_INVALID_ATTRIBUTE_COUNT",
    "attribute-unaligned": "MESH_PRIMITIVE_ACCESSOR_UNALIGNED",
    "shared-view-without-stride": "MESH_PRIMITIVE_ACCESSOR_WITHOUT_BYTESTRIDE",
    "indices-format": "MESH_PRIMITIVE_INDICES_ACCESSOR_INVALID_FORMAT",
    "indices-with-stride": "MESH_PRIMITIVE_INDICES_ACCESSOR_WITH_BYTESTRIDE",
    "too-few-texcoords": "MESH_PRIMITIVE_TOO_FEW_TEXCOORDS",
    "no-tangent-space": "MESH_PRIMITIVE_NO_TANGENT_SPACE",
    "second-parent": "NODE_PARENT_OVERRIDE", "scene-node-not-root": "SCENE_NON_ROOT_NODE",
    "node-cycle": "NODE_LOOP", "skin-without-joints": "NODE_SKIN_WITH_NON_SKINNED_MESH",
    "node-weights-count": "NODE_WEIGHTS_INVALID",
    "joints-without-common-root": "SKIN_NO_COMMON_ROOT",
    "skeleton-not-root": "SKIN_SKELETON_INVALID", "inverse-binds-format": "SKIN_IBM_INVALID_FORMAT",
    "inverse-binds-count": "INVALID_IBM_ACCESSOR_COUNT",
    "inverse-binds-stride": "SKIN_IBM_ACCESSOR_WITH_BYTESTRIDE",
    "skin-outside-scene": "NODE_SKIN_NO_SCENE",
    "input-format": "ANIMATION_SAMPLER_INPUT_ACCESSOR_INVALID_FORMAT",
    "input-without-bounds": "ANIMATION_SAMPLER_INPUT_ACCESSOR_WITHOUT_BOUNDS",
    "too-few-keyframes": "ANIMATION_SAMPLER_INPUT_ACCESSOR_TOO_FEW_ELEMENTS",
    "animation-stride": "ANIMATION_SAMPLER_ACCESSOR_WITH_BYTESTRIDE",
    "weights-without-targets": "ANIMATION_CHANNEL_TARGET_NODE_WEIGHTS_NO_MORPHS",
    "animated-matrix": "ANIMATION_CHANNEL_TARGET_NODE_MATRIX",
    "target-animated-twice": "ANIMATION_DUPLICATE_TARGETS",
    "output-format": "ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_FORMAT",
    "output-count": "ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_COUNT",
    "file-not-found": "IO_ERROR", "file-unreadable": "IO_ERROR",
    "buffer-too-short": "BUFFER_BYTE_LENGTH_MISMATCH", "glb-bin-missing": "BUFFER_MISSING_GLB_DATA",
    "image-view-stride": "IMAGE_BUFFER_VIEW_WITH_BYTESTRIDE",
    "image-truncated": "IMAGE_UNEXPECTED_EOS", "image-corrupt": "IMAGE_DATA_INVALID",
    "image-type-not-enabled": "IMAGE_NON_ENABLED_MIME_TYPE",
    "texture-source-type": "TEXTURE_INVALID_IMAGE_MIME_TYPE",
    "non-finite": "ACCESSOR_INVALID_FLOAT", "min-mismatch": "ACCESSOR_MIN_MISMATCH",
    "max-mismatch": "ACCESSOR_MAX_MISMATCH", "index-out-of-range": "ACCESSOR_INDEX_OOB",
    "index-restart-value": "ACCESSOR_INDEX_PRIMITIVE_RESTART",
    "normal-not-unit": "ACCESSOR_VECTOR3_NON_UNIT", "tangent-not-unit": "ACCESSOR_VECTOR3_NON_UNIT",
    "tangent-w": "ACCESSOR_INVALID_SIGN", "color-out-of-range": "ACCESSOR_NON_CLAMPED",
    "joint-out-of-range": "ACCESSOR_JOINTS_INDEX_OOB",
    "joint-repeated": "ACCESSOR_JOINTS_INDEX_DUPLICATE",
    "weight-negative": "ACCESSOR_WEIGHTS_NEGATIVE",
    "weights-not-normalized": "ACCESSOR_WEIGHTS_NON_NORMALIZED",
    "inverse-bind-not-affine": "ACCESSOR_INVALID_IBM",
    "input-negative": "ACCESSOR_ANIMATION_INPUT_NEGATIVE",
    "input-not-increasing": "ACCESSOR_ANIMATION_INPUT_NON_INCREASING",
    "output-rotation-not-unit": "ACCESSOR_ANIMATION_SAMPLER_OUTPUT_NON_NORMALIZED_QUATERNION",
}


@dataclass
class SuiteResult:
    valid: int = 0
    valid_loaded: int = 0
    valid_nothing_to_draw: int = 0
    valid_refused: list[str] = field(default_factory=list)
    invalid: int = 0
    invalid_refused: int = 0
    invalid_pointer: int = 0
    invalid_problem: int = 0
    invalid_missed: list[str] = field(default_factory=list)
    problem_missed: list[str] = field(default_factory=list)
    crashed: list[str] = field(default_factory=list)

    @property
    def pointer_share(self) -> float:
        return self.invalid_pointer / self.invalid if self.invalid else 1.0

    @property
    def problem_share(self) -> float:
        return self.invalid_problem / self.invalid if self.invalid else 1.0


def _place(message: dict) -> str | None:
    """How sjena's refusal names the place of a report message ("" for the whole document)."""
    if message.get("pointer"):
        return message["pointer"]
    if "offset" in message:
        return f"byte {message['offset']}"
    return ""


def run(suite: Path) -> SuiteResult:
    from sjena.assets import gltf
    from sjena.assets.gltf_check import validate
    from sjena.errors import InputError

    out = SuiteResult()
    for report_path in sorted(suite.rglob("*.report.json")):
        model = report_path.with_name(report_path.name[:-len(".report.json")])
        rel = str(model.relative_to(suite))
        report = json.loads(report_path.read_text())
        expected = [m for m in report["issues"]["messages"] if m["severity"] == 0]
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                gltf.load(model)
            refusal = None
        except InputError as e:
            refusal = str(e)
        except Exception as e:  # a crash is what this suite exists to catch
            out.crashed.append(f"{rel}: {type(e).__name__}: {e}")
            continue
        if not expected:
            out.valid += 1
            if refusal is None:
                out.valid_loaded += 1
            elif "no triangles to draw" in refusal:
                out.valid_nothing_to_draw += 1
            else:
                out.valid_refused.append(f"{rel}: {refusal}")
            continue
        out.invalid += 1
        first = expected[0]
        ours = validate(model).errors
        problem = bool(ours) and VALIDATOR_CODES.get(ours[0].code) == first["code"]
        out.invalid_problem += problem
        if not problem:
            got = ours[0].code if ours else None
            out.problem_missed.append(f"{rel}: expected {first['code']}, sjena's first error "
                                      f"is {got}")
        place = _place(first)
        if refusal is None or "\n" in refusal:
            named = False
        else:
            out.invalid_refused += 1
            named = f": {place}: " in refusal if place else problem
        out.invalid_pointer += named
        if not named:
            out.invalid_missed.append(f"{rel}: expected {first['code']} at {place!r}; got "
                                      f"{refusal!r}")
    return out


def table(r: SuiteResult) -> str:
    rows = [
        ("valid files (report: no errors)", r.valid, ""),
        ("  loaded", r.valid_loaded, ""),
        ("  refused only for nothing to draw", r.valid_nothing_to_draw, ""),
        ("  refused for another reason", len(r.valid_refused), ""),
        ("invalid files", r.invalid, ""),
        ("  refused in one line", r.invalid_refused, ""),
        ("  naming the first error's pointer", r.invalid_pointer,
         f"{100 * r.pointer_share:.1f} %"),
        ("  same problem as the first error", r.invalid_problem,
         f"{100 * r.problem_share:.1f} %"),
        ("crashes (not an InputError)", len(r.crashed), ""),
    ]
    width = max(len(name) for name, _, _ in rows)
    lines = [f"| {'':<{width}} | files |   share |", f"|{'-' * (width + 2)}|------:|--------:|"]
    lines += [f"| {name:<{width}} | {n:5d} | {share:>7} |" for name, n, share in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("suite", nargs="?", type=Path, default=DEFAULT)
    parser.add_argument("--list", action="store_true", help="list every disagreement")
    args = parser.parse_args(argv)
    if not args.suite.is_dir():
        print(f"{args.suite}: no such folder", file=sys.stderr)
        return 2
    r = run(args.suite)
    print(table(r))
    if args.list:
        for line in r.valid_refused + r.invalid_missed + r.problem_missed + r.crashed:
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
