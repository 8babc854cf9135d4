# The Debian/Ubuntu packages sjena needs from the system, found or installed. Sourced by
# scripts/setup.sh and scripts/lowest.sh (and by tests/test_setup_script.py, which runs each
# check against a fake system); defines functions only.
#
# A check looks for the files a package provides, never for the package itself (it works the
# same when they came another way): a library in ldconfig's cache or in the usual library
# folders, any of several paths. SJENA_SYSROOT (default empty: /) prefixes every path looked at,
# for the tests.

# Whether any of the given paths (globs already expanded by the caller) exists. Unlike `ls A B`,
# one path that is absent does not make the whole check fail.
sjena_any_file() {
  local p
  for p in "$@"; do
    [ -e "$p" ] && return 0
  done
  return 1
}

# ldconfig's cache of shared libraries. ldconfig lives in /sbin, which a normal user's PATH often
# lacks; no ldconfig at all gives an empty list (the folder checks below still count).
sjena_ldconfig_cache() {
  local cmd r="${SJENA_SYSROOT:-}"
  for cmd in "$(command -v ldconfig 2>/dev/null || true)" "$r/sbin/ldconfig" "$r/usr/sbin/ldconfig"; do
    if [ -n "$cmd" ] && [ -x "$cmd" ]; then
      "$cmd" -p 2>/dev/null || true
      return 0
    fi
  done
}

# Whether the shared library NAME (e.g. libEGL.so.1) is there. (No `ldconfig -p | grep -q`:
# under pipefail, grep's early exit can fail the pipeline and report a library as missing.)
sjena_has_lib() {
  local name="$1" r="${SJENA_SYSROOT:-}" cache
  cache="$(sjena_ldconfig_cache)"
  case "$cache" in
    *"	$name "*|*" $name "*) return 0 ;;
  esac
  sjena_any_file "$r"/usr/lib/*/"$name" "$r"/lib/*/"$name" "$r/usr/lib/$name" "$r/lib/$name" \
    "$r"/usr/lib64/"$name" "$r"/lib64/"$name"
}

# Debian packages missing for headless OpenGL through EGL, one a line: glcontext loads
# libEGL.so.1 and libGL.so.1 (glvnd); Mesa's EGL vendor file and its DRI drivers (llvmpipe is
# swrast_dri.so) provide the renderer where there is no GPU.
sjena_missing_egl() {
  local r="${SJENA_SYSROOT:-}"
  sjena_has_lib libEGL.so.1 || echo libegl1
  sjena_has_lib libGL.so.1 || echo libgl1
  sjena_any_file "$r"/usr/share/glvnd/egl_vendor.d/*mesa*.json || echo libegl-mesa0
  sjena_any_file "$r"/usr/lib/*/dri/swrast_dri.so "$r"/usr/lib/dri/swrast_dri.so \
    "$r"/usr/lib64/dri/swrast_dri.so || echo libgl1-mesa-dri
}

# Debian packages missing for the viewer's window (glfw draws through X11 and GLX: Xlib, its
# extensions, Mesa's GLX vendor), and with WITH_TEST=test also for its tests (Xvfb, a virtual
# display; xdotool, real input events; xwd, grabbing the window). One a line.
sjena_missing_window() {
  local pair
  for pair in libX11.so.6:libx11-6 libX11-xcb.so.1:libx11-xcb1 libXrandr.so.2:libxrandr2 \
      libXinerama.so.1:libxinerama1 libXcursor.so.1:libxcursor1 libXi.so.6:libxi6 \
      libGLX_mesa.so.0:libglx-mesa0; do
    sjena_has_lib "${pair%%:*}" || echo "${pair##*:}"
  done
  if [ "${1:-}" = test ]; then
    for pair in Xvfb:xvfb xdotool:xdotool xwd:x11-apps; do
      command -v "${pair%%:*}" >/dev/null 2>&1 || echo "${pair##*:}"
    done
  fi
}

# Install the packages named (as root, with apt-get), or else say which and how: with
# LEVEL=error stop with exit status 2, with LEVEL=note carry on. WHAT says what they are for.
sjena_install_or_report() {
  local level="$1" what="$2"
  shift 2
  [ "$#" -gt 0 ] || return 0
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "sjena setup: installing $what: $*"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@"
  elif [ "$level" = error ]; then
    echo "sjena setup: error: $what needs the Debian/Ubuntu packages: $*" >&2
    echo "  install them with: sudo apt-get install $*" >&2
    exit 2
  else
    echo "sjena setup: note: $what needs the Debian/Ubuntu packages: $* (sudo apt-get" \
      "install $*); until then the viewer cannot open a window and its window tests are" \
      "skipped" >&2
  fi
}

# The EGL packages, checked (SJENA_SKIP_EGL_CHECK=1 skips it, e.g. on a GPU host whose driver
# ships its own EGL) and installed or reported; then, with EXTRAS naming viewer or test, the
# window packages.
sjena_require_system_packages() {
  local extras="${1:-}" missing
  if [ "${SJENA_SKIP_EGL_CHECK:-0}" != 1 ]; then
    mapfile -t missing < <(sjena_missing_egl)
    sjena_install_or_report error "headless OpenGL (Mesa EGL)" "${missing[@]}"
  fi
  case ",${extras}," in
    *,test,*)
      mapfile -t missing < <(sjena_missing_window test)
      sjena_install_or_report note "the viewer's window and its tests" "${missing[@]}" ;;
    *,viewer,*|*,all,*)
      mapfile -t missing < <(sjena_missing_window)
      sjena_install_or_report note "the viewer's window" "${missing[@]}" ;;
  esac
}
