#!/usr/bin/env bash
# Sets up a fresh machine for sjena: Mesa's EGL (headless OpenGL) and a virtual environment in
# .venv with the package installed. Usage: scripts/setup.sh [EXTRAS], e.g. `scripts/setup.sh test`.
# Run by scripts/demo.sh and scripts/test.sh; safe to run again (it only adds what is missing),
# as root (it installs missing system packages with apt-get) or as a normal user (it names them).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
extras="${1:-}"

# --- 1. System packages ----------------------------------------------------------------------
# Mesa's EGL for headless OpenGL (stops with the packages to install when they are missing and
# this is not root); with the viewer or test extras also the window packages (a note only).
# scripts/system_deps.sh says what each check looks for; SJENA_SKIP_EGL_CHECK=1 skips the EGL
# one (a GPU host whose driver ships its own EGL).
# shellcheck source=scripts/system_deps.sh
. scripts/system_deps.sh
sjena_require_system_packages "$extras"

# --- 1c. The Khronos GLSL validator (extras test) ------------------------------------------
# tests/gpu/test_shader_files.py compiles every shader file alone with glslangValidator as well
# as with the driver; without it that half is skipped.
if [[ ",${extras}," == *,test,* ]] && ! command -v glslangValidator >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "sjena setup: installing glslang-tools (glslangValidator)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends glslang-tools
  else
    echo "sjena setup: note: the shader-file tests also use glslangValidator (sudo apt-get" \
      "install glslang-tools); until then they check the files with the driver only" >&2
  fi
fi

# --- 2. Python environment ------------------------------------------------------------------
py="${PYTHON:-python3}"
if ! "$py" -c 'import sys; sys.exit(sys.version_info < (3, 10))' 2>/dev/null; then
  echo "sjena setup: error: Python >= 3.10 is needed (set PYTHON=/path/to/python3.x)" >&2
  exit 2
fi
if [ ! -x .venv/bin/python ]; then
  if ! "$py" -m venv .venv >/dev/null 2>&1; then
    rm -rf .venv  # a half-made one (no pip) would fail the next run in a less clear way
    echo "sjena setup: error: '$py -m venv' failed: install the venv module (Debian/Ubuntu:" \
      "sudo apt-get install python3-venv) or set PYTHON=/path/to/python3.x" >&2
    exit 2
  fi
fi
spec="."
[ -n "$extras" ] && spec=".[${extras}]"
.venv/bin/python -m pip install -q --disable-pip-version-check -e "$spec"
