#!/usr/bin/env bash
# Quick start, command 1: set up (Mesa EGL, .venv, the package) and render the demo figures
# into out/. Extra arguments go to `sjena demo` (e.g. --size 1920x1080).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
cd "$root"
.venv/bin/sjena info
exec .venv/bin/sjena demo -o out "$@"
