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

# --- 1b. A window for the viewer (extras viewer or test) -----------------------------------
# glfw (imgui-bundle's build) draws through X11 and GLX: Xlib and its extensions, and Mesa's GLX
# vendor. The tests also run Xvfb (a virtual display), xdotool (real input events) and xwd
# (grabbing the window). Missing ones are installed as root with apt-get, else named: the viewer
# then cannot open a window and its window tests are skipped; everything else works.
case ",${extras}," in
  *,viewer,*|*,test,*)
    missing=()
    libs="$(ldconfig -p 2>/dev/null || true)"
    for pair in libX11.so.6:libx11-6 libX11-xcb.so.1:libx11-xcb1 libXrandr.so.2:libxrandr2 \
        libXinerama.so.1:libxinerama1 libXcursor.so.1:libxcursor1 libXi.so.6:libxi6 \
        libGLX_mesa.so.0:libglx-mesa0; do
      grep -q "${pair%%:*} " <<<"$libs" || missing+=("${pair##*:}")
    done
    if [[ ",${extras}," == *,test,* ]]; then
      for pair in Xvfb:xvfb xdotool:xdotool xwd:x11-apps; do
        command -v "${pair%%:*}" >/dev/null 2>&1 || missing+=("${pair##*:}")
      done
    fi
    if [ "${#missing[@]}" -gt 0 ]; then
      if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        echo "sjena setup: installing window and virtual-display packages: ${missing[*]}"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
          "${missing[@]}"
      else
        echo "sjena setup: note: the viewer's window needs the Debian/Ubuntu packages:" \
          "${missing[*]} (sudo apt-get install ${missing[*]}); until then it cannot open a" \
          "window and its window tests are skipped" >&2
      fi
    fi
    ;;
esac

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
  "$py" -m venv .venv
fi
spec="."
[ -n "$extras" ] && spec=".[${extras}]"
.venv/bin/python -m pip install -q --disable-pip-version-check -e "$spec"
