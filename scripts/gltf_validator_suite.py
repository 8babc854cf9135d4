"""Run sjena's glTF importer over the Khronos glTF-Validator's test suite and print how it
agrees with the validator's expected reports.

For each model beside its ``.report.json``: a valid one (no errors in the report) must load, or
be refused only for having nothing to draw; an invalid one must be refused with one line that
names the place of the report's first error (its JSON pointer, or the GLB byte offset; for the
whole document, the same issue code). Also counted: whether sjena's first error has the
validator's code.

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


@dataclass
class SuiteResult:
    valid: int = 0
    valid_loaded: int = 0
    valid_nothing_to_draw: int = 0
    valid_refused: list[str] = field(default_factory=list)
    invalid: int = 0
    invalid_named: int = 0
    invalid_same_code: int = 0
    invalid_missed: list[str] = field(default_factory=list)
    crashed: list[str] = field(default_factory=list)

    @property
    def named_share(self) -> float:
        return self.invalid_named / self.invalid if self.invalid else 1.0


def run(suite: Path) -> SuiteResult:
    from sjena.assets import gltf
    from sjena.assets.gltf_validate import validate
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
        same_code = bool(ours) and ours[0].code == first["code"]
        out.invalid_same_code += same_code
        if refusal is None or "\n" in refusal:
            named = False
        elif first.get("pointer"):
            named = f": {first['pointer']}: " in refusal
        elif "offset" in first:
            named = f": byte {first['offset']}: " in refusal
        else:
            named = same_code
        out.invalid_named += named
        if not named:
            out.invalid_missed.append(f"{rel}: expected {first['code']} at "
                                      f"{first.get('pointer', first.get('offset'))!r}; got "
                                      f"{refusal!r}")
    return out


def table(r: SuiteResult) -> str:
    rows = [
        ("valid files (report: no errors)", r.valid, ""),
        ("  loaded", r.valid_loaded, ""),
        ("  refused only for nothing to draw", r.valid_nothing_to_draw, ""),
        ("  refused for another reason", len(r.valid_refused), ""),
        ("invalid files", r.invalid, ""),
        ("  refused naming the first error's place", r.invalid_named,
         f"{100 * r.named_share:.1f} %"),
        ("  sjena's first error has the validator's code", r.invalid_same_code,
         f"{100 * r.invalid_same_code / max(r.invalid, 1):.1f} %"),
        ("crashes (not an InputError)", len(r.crashed), ""),
    ]
    width = max(len(name) for name, _, _ in rows)
    lines = [f"| {'':<{width}} | files | share |", f"|{'-' * (width + 2)}|------:|------:|"]
    lines += [f"| {name:<{width}} | {n:5d} | {share:>5} |" for name, n, share in rows]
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
        for line in r.valid_refused + r.invalid_missed + r.crashed:
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
