"""The package as a user gets it. Build the sdist and, from the unpacked sdist, the wheel (what
``python -m build`` does); check that both hold every file of the package (every shader stage,
the scene files, whatever suffix comes next) and the metadata; install the wheel into a fresh
virtual environment outside the repository and run a part of the test suite (both pipelines),
``sjena`` itself and a version check against the installed copy, never against ``src/``.

The fresh environment gets its dependencies from the environment running these tests (a ``.pth``
line naming its site-packages: no network, no second download), while sjena itself comes only
from the wheel: pip installs it with ``--no-deps --no-index`` into the environment's own
site-packages, which comes first on ``sys.path``, and the tests assert that ``sjena.__file__``
lies there. A ``.pth`` line adds a folder, not the ``.pth`` files inside it, so an editable
install of sjena in the outer environment stays inactive.
"""

from __future__ import annotations

import ast
import os
import shutil
import site
import subprocess
import sys
import tarfile
import zipfile
from email.parser import HeaderParser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: test files run against the installed wheel: the compute pipeline (and its comparison with the
#: raster one), the shader composer on the packaged GLSL, the packaged scene files, shadow
#: mapping, the OBJ path (trimesh) and the optional-dependency messages. Found by name anywhere
#: under tests/, so moving a file between folders keeps it in the list.
INSTALLED_TESTS = ("test_visibility_buffer.py", "test_shaders.py", "test_scenefile.py",
                   "test_shadow_mapping.py", "test_obj.py", "test_optional.py")

#: the distributions a plain `pip install sjena` brings (the rest are extras)
#: (no pygltflib: the glTF loader reads the JSON itself; the tests use it to write files)
CORE = {"moderngl", "glcontext", "numpy", "pillow", "pypng", "click", "tqdm", "tomli",
        "trimesh"}

_SKIP = {".git", ".venv", ".venv-lowest", "out", "build", "dist", "__pycache__", ".pytest_cache",
         ".ruff_cache"}


def _clean_env() -> dict[str, str]:
    """The environment without anything that would put the repository's src/ on sys.path."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PYTHONNOUSERSITE"] = "1"
    return env


def _run(cmd: list, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    res = subprocess.run([str(c) for c in cmd], cwd=cwd, env=_clean_env(), capture_output=True,
                         text=True, timeout=timeout)
    assert res.returncode == 0, (f"{' '.join(map(str, cmd))} exited {res.returncode}\n"
                                 f"{res.stdout[-6000:]}\n{res.stderr[-6000:]}")
    return res


def _source_files() -> list[Path]:
    """The files a checkout holds: git's tracked and untracked-not-ignored files, or, outside a
    git checkout (an unpacked sdist), every file but caches and environments."""
    if (ROOT / ".git").exists() and shutil.which("git"):
        out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others",
                              "--exclude-standard"], cwd=ROOT, capture_output=True, check=True)
        return [Path(p) for p in out.stdout.decode().split("\0") if p and (ROOT / p).is_file()]
    return [p.relative_to(ROOT) for p in ROOT.rglob("*")
            if p.is_file() and not _SKIP & set(p.relative_to(ROOT).parts)]


def _package_files(tree: Path) -> set[str]:
    pkg = tree / "src" / "sjena"
    return {p.relative_to(pkg.parent).as_posix() for p in pkg.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}


def _source_version(tree: Path) -> str:
    """``__version__`` as written in sjena/__init__.py, the one place it is kept."""
    module = ast.parse((tree / "src" / "sjena" / "__init__.py").read_text())
    for node in module.body:
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "__version__" for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError("sjena/__init__.py sets no __version__")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """(copy of the checkout, sdist, wheel), built from a copy so the checkout gets no
    build/ or egg-info."""
    try:
        import build  # noqa: F401
    except ImportError:
        pytest.fail("the packaging test needs the build package: pip install -e '.[test]'")
    tmp = tmp_path_factory.mktemp("packaging")
    tree = tmp / "checkout"
    for rel in _source_files():
        dest = tree / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, dest)
    dist = tmp / "dist"
    # No --sdist/--wheel: build makes the sdist, unpacks it and builds the wheel from that, so
    # a file the sdist lacks is missing from the wheel too.
    _run([sys.executable, "-m", "build", "--outdir", dist, tree], cwd=tmp)
    (sdist,) = dist.glob("*.tar.gz")
    (wheel,) = dist.glob("*.whl")
    return tree, sdist, wheel


def _metadata(wheel: Path):
    with zipfile.ZipFile(wheel) as z:
        (name,) = [n for n in z.namelist() if n.endswith(".dist-info/METADATA")]
        return HeaderParser().parsestr(z.read(name).decode())


def test_wheel_and_sdist_hold_every_package_file(built):
    tree, sdist, wheel = built
    expected = _package_files(tree)
    suffixes = {Path(f).suffix for f in expected}
    assert {".py", ".glsl", ".vert", ".frag", ".comp", ".toml", ".typed"} <= suffixes
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
    in_wheel = {n for n in names if n.startswith("sjena/")}
    assert in_wheel == expected, (sorted(expected - in_wheel), sorted(in_wheel - expected))
    version = _source_version(tree)
    with tarfile.open(sdist) as t:
        top = f"sjena-{version}/"
        members = {m.name[len(top):] for m in t.getmembers() if m.isfile()}
    in_sdist = {m[len("src/"):] for m in members if m.startswith("src/sjena/")}
    assert in_sdist == expected, (sorted(expected - in_sdist), sorted(in_sdist - expected))
    for f in ("LICENSE", "README.md", "CHANGELOG.md", "pyproject.toml", "tests/conftest.py",
              "scripts/setup.sh"):
        assert f in members, f
    assert f"sjena-{version}.dist-info/licenses/LICENSE" in names


def test_wheel_metadata(built):
    from packaging.requirements import Requirement

    tree, _, wheel = built
    meta = _metadata(wheel)
    assert meta["Version"] == _source_version(tree)
    assert meta["License-Expression"] == "MIT"
    assert meta.get_all("License-File") == ["LICENSE"]
    classifiers = meta.get_all("Classifier")
    for c in ("Operating System :: POSIX :: Linux", "Topic :: Multimedia :: Graphics :: 3D "
              "Rendering", "Typing :: Typed", *(f"Programming Language :: Python :: 3.{m}"
                                                for m in range(10, 14))):
        assert c in classifiers, c
    reqs = [Requirement(r) for r in meta.get_all("Requires-Dist")]
    core = {r.name.lower() for r in reqs if "extra" not in str(r.marker or "")}
    assert core == CORE
    for r in reqs:  # every requirement has a floor
        assert any(s.operator == ">=" for s in r.specifier) or r.name == "sjena", r
    extras = set(meta.get_all("Provides-Extra"))
    assert {"reference", "quality", "viewer", "ray", "exr", "trimesh", "video", "notebook",
            "compressed", "all", "test"} <= extras


def test_the_installed_wheel_runs(built, tmp_path):
    _, _, wheel = built
    venv = tmp_path / "venv"
    # the venv from the interpreter's base (not this environment's packages); no pip of its own:
    # this environment's pip installs into it (--python)
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=tmp_path)
    py = venv / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "--no-index",
          "--no-compile", "-q", wheel], cwd=tmp_path)
    purelib = Path(_run([py, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                        cwd=tmp_path).stdout.strip())
    outer = [p for p in site.getsitepackages() if Path(p).is_dir()]
    (purelib / "_outer_dependencies.pth").write_text("".join(f"{p}\n" for p in outer))

    # the wheel's copy is the one imported, with the wheel's version, and its dependencies
    # (core and reference) are installed at versions its metadata allows
    check = f"""
import importlib.metadata as md, sys
from packaging.requirements import Requirement
import sjena
assert sjena.__file__.startswith({str(purelib)!r}), sjena.__file__
assert not [p for p in sys.path if p.rstrip("/").endswith("/src")], sys.path
assert md.version("sjena") == sjena.__version__, (md.version("sjena"), sjena.__version__)
for line in md.requires("sjena"):
    r = Requirement(line)
    if r.marker is None or r.marker.evaluate({{"extra": "reference"}}):
        assert r.specifier.contains(md.version(r.name), prereleases=True), (r, md.version(r.name))
print(sjena.__version__)
"""
    _run([py, "-c", check], cwd=tmp_path)

    # a part of the test suite, from a copy of tests/ (and docs/, whose examples some tests
    # parse) outside the repository
    run_dir = tmp_path / "run"
    for folder in ("tests", "docs"):
        shutil.copytree(ROOT / folder, run_dir / folder,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    files = []
    for name in INSTALLED_TESTS:
        found = sorted((run_dir / "tests").rglob(name))
        assert len(found) == 1, f"{name}: expected one such file under tests/, found {found}"
        files.append(found[0].relative_to(run_dir))
    res = _run([py, "-m", "pytest", "-q", "-p", "no:cacheprovider", *files], cwd=run_dir,
               timeout=900)
    summary = res.stdout.strip().splitlines()[-1]
    assert " passed" in summary and "failed" not in summary, summary

    # the console script, on both pipelines
    for pipeline in ("raster", "compute"):
        out = tmp_path / f"{pipeline}.png"
        _run([venv / "bin" / "sjena", "render", "shadows", "-o", out, "--size", "64x48",
              "--pipeline", pipeline], cwd=tmp_path)
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
