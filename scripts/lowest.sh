#!/usr/bin/env bash
# The floors of pyproject.toml, checked: a separate virtual environment (.venv-lowest) with every
# direct dependency, extras included, at the lowest release the package allows (uv's
# `--resolution lowest-direct`), then the tests that exercise each of them. It prints the
# installed version of each direct dependency beside its floor and fails if one is not at it.
# Usage: scripts/lowest.sh [PYTEST ARGS]; PYTHON=/path/to/python3.10 picks the interpreter (the
# oldest Python the package supports is the strictest check; default python3), and
# SJENA_LOWEST_EXTRAS=reference,quality,... the extras (default: all of them, through `test`),
# e.g. without viewer on Python 3.10, where imgui-bundle has no wheel and would be compiled.
# Needs Mesa's EGL like scripts/setup.sh (it checks for it) and the network to PyPI. Takes about
# 10 minutes on 2 cores, most of it the Ray tests: a job of its own, not part of .ci/run.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
# shellcheck source=scripts/system_deps.sh
. scripts/system_deps.sh
sjena_require_system_packages
py="${PYTHON:-python3}"
env="$root/.venv-lowest"
rm -rf "$env"
"$py" -m venv "$env"
"$env/bin/python" -m pip install -q --disable-pip-version-check uv
extras="${SJENA_LOWEST_EXTRAS:-test}"
spec=(-e ".[$extras]")
if [ "$extras" != test ]; then
  # the test tools of the `test` extra (pytest, hypothesis, ...), at their floors too; read with
  # pip's own TOML parser, as Python 3.10 has no tomllib
  mapfile -t tools < <("$env/bin/python" -c '
try:
    import tomllib
except ModuleNotFoundError:
    from pip._vendor import tomli as tomllib
test = tomllib.load(open("pyproject.toml", "rb"))["project"]["optional-dependencies"]["test"]
print("\n".join(r for r in test if not r.startswith("sjena")))')
  spec+=("${tools[@]}")
fi
"$env/bin/uv" pip install -q --python "$env/bin/python" --resolution lowest-direct "${spec[@]}"

# Every direct requirement (core and extras) at its floor, or say which is not.
"$env/bin/python" - <<'EOF'
import importlib.metadata as md
import sys

from packaging.requirements import Requirement
from packaging.version import Version

try:
    import tomllib
except ModuleNotFoundError:
    import tomli as tomllib

project = tomllib.load(open("pyproject.toml", "rb"))["project"]
installed = {d.metadata["Name"].lower() for d in md.distributions()}
reqs = [Requirement(r) for r in project["dependencies"]]
for extra in project["optional-dependencies"].values():  # those of the extras installed
    reqs += [Requirement(r) for r in extra
             if not r.startswith("sjena") and Requirement(r).name.lower() in installed]
bad = []
print(f"Python {sys.version.split()[0]}")
print(f"{'dependency':<16} {'floor':<14} installed")
for r in sorted(reqs, key=lambda r: r.name.lower()):
    if r.marker is not None and not r.marker.evaluate():
        continue
    floor = next((s.version for s in r.specifier if s.operator == ">="), None)
    have = md.version(r.name)
    print(f"{r.name:<16} {floor or '-':<14} {have}")
    if floor is not None and Version(have) != Version(floor):
        bad.append(f"{r.name} {have} (floor {floor})")
if bad:
    sys.exit("not at the floor (no release of it installs here?): " + ", ".join(bad))
EOF

# The tests of what each dependency does: moderngl/glcontext (both pipelines), numpy, Pillow and
# pypng (outputs, height maps), click (the CLI), pygltflib (glTF), trimesh (OBJ), embreex (the
# reference), matplotlib (quality.png), openexr and tqdm (batch), glfw and imgui-bundle (the
# viewer, under Xvfb where it is installed), ray (batch on a local Ray cluster), tomli (3.10).
# Found by name under tests/, wherever they live.
files=()
for name in test_visibility_buffer.py test_shaders.py test_scenefile.py test_shadow_mapping.py \
    test_obj.py test_gltf.py test_reference.py test_quality.py test_quality_plot.py \
    test_heightmap.py test_cli.py test_optional.py test_job.py test_viewer.py test_ray.py; do
  found="$(find tests -name "$name" -not -path '*/__pycache__/*')"
  if [ "$(printf '%s\n' "$found" | grep -c .)" != 1 ]; then
    echo "scripts/lowest.sh: expected one tests/**/$name, found: ${found:-none}" >&2
    exit 2
  fi
  case "$name" in  # the tests of an extra left out
    test_viewer.py) "$env/bin/python" -c 'import imgui_bundle' 2>/dev/null || continue ;;
    test_ray.py) "$env/bin/python" -c 'import ray' 2>/dev/null || continue ;;
  esac
  files+=("$found")
done
set +e
env -u PYTHONPATH "$env/bin/python" -m pytest -q -p no:cacheprovider "${files[@]}" "$@"
rc=$?
set -e
[ "$rc" = 5 ] && { echo "pytest collected no tests for this selection"; exit 0; }
exit "$rc"
