#!/usr/bin/env bash
# Make the peer renderers' virtual environments for benchmarks/peers.py, each from scratch:
#
#   bash benchmarks/peers_setup.sh [pyrender] [panda3d] [pygfx]     (default: all three)
#
# benchmarks/.pyrender-venv   pyrender 0.1.45, numpy 1.26 (pyrender needs numpy < 2), PyOpenGL
#                             (the same environment run.py's pyrender benchmark uses)
# benchmarks/.panda3d-venv    Panda3D 1.10.16 (its p3headlessgl EGL display)
# benchmarks/.pygfx-venv      pygfx 0.17 on wgpu-py 0.33 (wgpu-native needs a Vulkan driver:
#                             here Mesa's lavapipe, from Debian's mesa-vulkan-drivers)
#
# The pins are in benchmarks/requirements/<name>.txt, complete lists installed with --no-deps so
# that nothing else is resolved. The folders are ignored by git (benchmarks/.gitignore). sjena
# and the raw floor run in sjena's own environment (the Python that runs peers.py). PYTHON
# picks the interpreter the environments are made from (default python3). Each environment is
# checked by importing what its worker imports; the script stops at the first failure.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
PYTHON="${PYTHON:-python3}"
names=("$@")
if [ ${#names[@]} -eq 0 ]; then
    names=(pyrender panda3d pygfx)
fi

check_pyrender='import os; os.environ["PYOPENGL_PLATFORM"] = "egl"; os.environ["PYGLET_HEADLESS"] = "true"
import numpy, pyrender, PIL; print("pyrender", pyrender.__version__, "numpy", numpy.__version__)'
check_panda3d='import numpy, PIL, panda3d.core as p; print("panda3d", p.PandaSystem.getVersionString(), "numpy", numpy.__version__)'
check_pygfx='import numpy, PIL, pygfx, wgpu, rendercanvas.offscreen
print("pygfx", pygfx.__version__, "wgpu", wgpu.__version__, "numpy", numpy.__version__)
print("adapter:", wgpu.gpu.request_adapter_sync().info["device"])'

for name in "${names[@]}"; do
    req="$HERE/requirements/$name.txt"
    if [ ! -f "$req" ]; then
        echo "peers_setup.sh: unknown peer '$name' (expected pyrender, panda3d or pygfx)" >&2
        exit 2
    fi
    if [ "$name" = pygfx ] && ! ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1 && \
            [ -z "${VK_ICD_FILENAMES:-}" ]; then
        echo "peers_setup.sh: no Vulkan driver for wgpu (Mesa's lavapipe ICD file is missing):" \
             "install it first, e.g. apt-get install mesa-vulkan-drivers" >&2
        exit 2
    fi
    venv="$HERE/.$name-venv"
    echo "== $name: $venv"
    rm -rf "$venv"
    "$PYTHON" -m venv "$venv"
    "$venv/bin/python" -m pip install -q --disable-pip-version-check --no-deps -r "$req"
    check="check_$name"
    (cd "$HERE" && "$venv/bin/python" -c "${!check}")
done
echo "done: python benchmarks/peers.py runs them"
