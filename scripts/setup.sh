#!/usr/bin/env bash
# Sets up a fresh machine for sjena: Mesa's EGL (headless OpenGL) and a virtual environment in
# .venv with the package installed. Usage: scripts/setup.sh [EXTRAS], e.g. `scripts/setup.sh test`.
# Sourced by scripts/demo.sh and scripts/test.sh; safe to run again (it only adds what is missing).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
extras="${1:-}"

# --- 1. Headless OpenGL through EGL --------------------------------------------------------
# glcontext loads libEGL.so.1 and libGL.so.1 (glvnd); Mesa's EGL vendor and its DRI drivers
# provide llvmpipe where there is no GPU. SJENA_SKIP_EGL_CHECK=1 skips this (e.g. a GPU host
# whose driver ships its own EGL).
if [ "${SJENA_SKIP_EGL_CHECK:-0}" != 1 ]; then
  missing=()
  libs="$(ldconfig -p 2>/dev/null || true)"
  grep -q 'libEGL\.so\.1 ' <<<"$libs" || missing+=(libegl1)
  grep -q 'libGL\.so\.1 ' <<<"$libs" || missing+=(libgl1)
  ls /usr/share/glvnd/egl_vendor.d/*mesa*.json >/dev/null 2>&1 || missing+=(libegl-mesa0)
  ls /usr/lib/*/dri/swrast_dri.so /usr/lib/dri/swrast_dri.so >/dev/null 2>&1 \
    || missing+=(libgl1-mesa-dri)
  if [ "${#missing[@]}" -gt 0 ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
      echo "sjena setup: installing Mesa EGL packages: ${missing[*]}"
      apt-get update -qq
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
    else
      echo "sjena setup: error: headless OpenGL needs the Debian/Ubuntu packages: ${missing[*]}" >&2
      echo "  install them with: sudo apt-get install ${missing[*]}" >&2
      exit 2
    fi
  fi
fi

# --- 2. Python environment ------------------------------------------------------------------
py="${PYTHON:-python3}"
if ! "$py" -c 'import sys; sys.exit(sys.version_info < (3, 10))' 2>/dev/null; then
  echo "sjena setup: error: Python >= 3.10 is needed (set PYTHON=/path/to/python3.x)" >&2
  exit 2
fi
if [ ! -x .venv/bin/python ]; then
  "$py" -m venv .venv
fi
spec="."
[ -n "$extras" ] && spec=".[${extras}]"
.venv/bin/python -m pip install -q --disable-pip-version-check -e "$spec"
