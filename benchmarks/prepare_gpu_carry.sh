#!/usr/bin/env bash
# Fill the folders that benchmarks/gpu_run.sh installs from on the offline GPU machine
# (x86-64, Python 3.12, numpy 2.x already there, NVIDIA driver, no internet):
#
#   .whl/           wheels of what sjena and the benchmark import at run time (cp312, manylinux)
#   .whl-pyrender/  pyrender 0.1.45 and what it imports for offscreen rendering, numpy < 2,
#                   for a separate --target install; fallback/ holds PyOpenGL 3.1.7
#
# .gl/ (the Debian GL loader .debs) is the lead's to prepare. All three are listed in
# .git/info/exclude (not .gitignore), so git leaves them alone and the device tool carries them
# when named. Run from anywhere, with network access to the package index:
#
#   bash benchmarks/prepare_gpu_carry.sh
#
# Prints the size of each folder and of the repository; the total must stay under 60 MB.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
PY=${PYTHON:-python3}

# What `import sjena`, `sjena info`, the benchmark and batch_bench import at run time, pinned to
# the versions the suite was measured with here (numpy is on the GPU machine already).
SJENA_WHEELS=(moderngl==5.13.0 glcontext==3.1.0 pillow==13.0.0 pypng==0.20220715.0
              click==8.5.1 tqdm==4.70.1)
# pyrender's import-time needs (pyrender/__init__ imports its viewer, hence pyglet, imageio and
# freetype-py; scene.py networkx; mesh.py and node.py trimesh). scipy is not among them:
# trimesh reaches it only for vertex normals and graph work, which pyrender_bench.py never
# asks for (it builds Primitives from sjena's own normals). Pillow comes from .whl/.
PYRENDER_WHEELS=(pyrender==0.1.45 numpy==1.26.4 trimesh==5.2.5 networkx==3.6.1 pyglet==2.1.19
                 freetype-py==2.5.1 imageio==2.38.2 six==1.17.0)
PLATFORM=(--only-binary=:all: --python-version 3.12 --implementation cp
          --platform manylinux_2_28_x86_64 --platform manylinux_2_17_x86_64
          --platform manylinux2014_x86_64)

download() {  # download DEST NAME==VERSION...
    local dest=$1
    shift
    mkdir -p "$dest"
    for spec in "$@"; do
        "$PY" -m pip download -q --disable-pip-version-check --no-deps "${PLATFORM[@]}" \
            -d "$dest" "$spec"
    done
}

rm -rf .whl .whl-pyrender
download .whl "${SJENA_WHEELS[@]}"
download .whl-pyrender "${PYRENDER_WHEELS[@]}"
# PyOpenGL 3.1.0 (pyrender's pin) is published as a source archive only: build its pure-Python
# wheel here. 3.1.7 (a wheel) is the fallback if EGL fails with 3.1.0.
"$PY" -m pip wheel -q --disable-pip-version-check --no-deps -w .whl-pyrender PyOpenGL==3.1.0
download .whl-pyrender/fallback PyOpenGL==3.1.7

for line in /.whl/ /.whl-pyrender/ /.gl/; do
    grep -qxF "$line" .git/info/exclude 2>/dev/null || echo "$line" >>.git/info/exclude
done

mb() { du -sk "$@" 2>/dev/null | awk '{s += $1} END {printf "%.1f", s / 1024}'; }
repo_kb=$( (git ls-files -z; git ls-files -z --others --exclude-standard) |
    xargs -0 -r du -ck 2>/dev/null | awk '/\ttotal$/ {s += $1} END {print s + 0}')
repo=$(awk -v k="$repo_kb" 'BEGIN {printf "%.1f", k / 1024}')
whl=$(mb .whl)
pyr=$(mb .whl-pyrender)
gl=$(mb .gl)
total=$(awk -v a="$whl" -v b="$pyr" -v c="$gl" -v d="$repo" 'BEGIN {printf "%.1f", a + b + c + d}')
echo ".whl           $whl MB  ($(ls .whl | wc -l) wheels)"
echo ".whl-pyrender  $pyr MB  ($(find .whl-pyrender -name '*.whl' | wc -l) wheels)"
echo ".gl            $gl MB  ($(ls .gl 2>/dev/null | wc -l) files)"
echo "repository     $repo MB  (tracked and untracked, not ignored)"
echo "total          $total MB  (limit 60 MB)"
awk -v t="$total" 'BEGIN {exit !(t < 60)}' || { echo "over the 60 MB limit" >&2; exit 1; }
