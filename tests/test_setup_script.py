"""scripts/system_deps.sh, the system-package checks of scripts/setup.sh, against a fake system:
a folder standing for / (SJENA_SYSROOT) holding just the files chosen, a fake ldconfig printing
a chosen cache, and fake `id` and `apt-get` (a normal user or root; apt-get records what it was
asked to install). PATH holds the fakes alone: the checks use bash's builtins and nothing else,
so a tool installed here cannot leak in. Each check is run with its files present and absent."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "system_deps.sh"
BASH = shutil.which("bash")

#: the files each EGL package provides, as Debian 12 lays them out (x86_64)
EGL_FILES = {
    "libegl1": ["usr/lib/x86_64-linux-gnu/libEGL.so.1"],
    "libgl1": ["usr/lib/x86_64-linux-gnu/libGL.so.1"],
    "libegl-mesa0": ["usr/share/glvnd/egl_vendor.d/50_mesa.json"],
    "libgl1-mesa-dri": ["usr/lib/x86_64-linux-gnu/dri/swrast_dri.so"],
}
WINDOW_LIBS = {"libx11-6": "libX11.so.6", "libx11-xcb1": "libX11-xcb.so.1",
               "libxrandr2": "libXrandr.so.2", "libxinerama1": "libXinerama.so.1",
               "libxcursor1": "libXcursor.so.1", "libxi6": "libXi.so.6",
               "libglx-mesa0": "libGLX_mesa.so.0"}
TEST_TOOLS = {"xvfb": "Xvfb", "xdotool": "xdotool", "x11-apps": "xwd"}


class FakeSystem:
    def __init__(self, tmp: Path):
        self.root = tmp / "root"
        self.bin = tmp / "bin"
        self.log = tmp / "apt.log"
        self.root.mkdir()
        self.bin.mkdir()
        self.uid = 1000
        self.cache: list[str] = []  # library names in the fake ldconfig cache

    def add(self, *paths: str) -> None:
        for rel in paths:
            f = self.root / rel
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_text("")

    def tool(self, name: str, body: str) -> None:
        f = self.bin / name
        f.write_text(f"#!/bin/bash\n{body}\n")
        f.chmod(0o755)

    def run(self, call: str) -> subprocess.CompletedProcess:
        self.tool("id", f'[ "$1" = -u ] && echo {self.uid}')
        self.tool("apt-get", f'echo "$*" >> {self.log}')
        cache = "".join(f"\t{lib} (libc6,x86-64) => /opt/x/{lib}\\n" for lib in self.cache)
        self.tool("ldconfig", f'printf "{len(self.cache)} libs found in cache\\n{cache}"')
        env = {**os.environ, "SJENA_SYSROOT": str(self.root), "PATH": str(self.bin)}
        env.pop("SJENA_SKIP_EGL_CHECK", None)
        return subprocess.run([BASH, "-c", f"set -euo pipefail; . {SCRIPT}; {call}"],
                              env=env, capture_output=True, text=True, timeout=60)

    def lines(self, call: str) -> list[str]:
        res = self.run(call)
        assert res.returncode == 0, res.stderr
        return res.stdout.split()

    def apt_calls(self) -> list[str]:
        return self.log.read_text().splitlines() if self.log.exists() else []


@pytest.fixture
def system(tmp_path) -> FakeSystem:
    return FakeSystem(tmp_path)


def _full_egl(system: FakeSystem, without: str = "") -> None:
    for package, files in EGL_FILES.items():
        if package != without:
            system.add(*files)


def test_nothing_is_missing_when_every_egl_file_is_there(system):
    _full_egl(system)
    assert system.lines("sjena_missing_egl") == []


@pytest.mark.parametrize("package", sorted(EGL_FILES))
def test_each_missing_egl_package_is_named_alone(system, package):
    _full_egl(system, without=package)
    assert system.lines("sjena_missing_egl") == [package]


def test_an_empty_system_misses_every_egl_package(system):
    assert sorted(system.lines("sjena_missing_egl")) == sorted(EGL_FILES)


@pytest.mark.parametrize("driver", ["usr/lib/x86_64-linux-gnu/dri/swrast_dri.so",
                                    "usr/lib/aarch64-linux-gnu/dri/swrast_dri.so",
                                    "usr/lib/dri/swrast_dri.so", "usr/lib64/dri/swrast_dri.so"])
def test_the_dri_driver_is_found_in_any_of_its_folders(system, driver):
    # the old check (`ls A B`) failed whenever one of its two paths was absent
    _full_egl(system, without="libgl1-mesa-dri")
    system.add(driver)
    assert system.lines("sjena_missing_egl") == []


def test_libraries_are_found_in_ldconfigs_cache_alone(system):
    _full_egl(system, without="libegl1")
    system.cache = ["libEGL.so.1"]
    assert system.lines("sjena_missing_egl") == []
    system.cache = ["libEGL.so.1.1.0", "libEGLX.so.1"]  # other names do not count
    assert system.lines("sjena_missing_egl") == ["libegl1"]


def test_libraries_are_found_in_folders_without_ldconfig(system):
    # a normal user's PATH often lacks /sbin: the fake ldconfig fails, the folders still count
    _full_egl(system)
    system.cache = []
    system.tool("ldconfig", "exit 1")
    res = system.run("sjena_missing_egl")
    assert res.returncode == 0 and res.stdout == "", res.stderr


@pytest.mark.parametrize("package", sorted(WINDOW_LIBS))
def test_each_window_library(system, package):
    system.add(*(f"usr/lib/x86_64-linux-gnu/{lib}" for p, lib in WINDOW_LIBS.items()
                 if p != package))
    assert system.lines("sjena_missing_window") == [package]
    system.add(f"usr/lib/x86_64-linux-gnu/{WINDOW_LIBS[package]}")
    assert system.lines("sjena_missing_window") == []


@pytest.mark.parametrize("package", sorted(TEST_TOOLS))
def test_each_test_tool(system, package):
    system.add(*(f"usr/lib/x86_64-linux-gnu/{lib}" for lib in WINDOW_LIBS.values()))
    for p, command in TEST_TOOLS.items():
        if p != package:
            system.tool(command, "true")
    assert system.lines("sjena_missing_window test") == [package]
    system.tool(TEST_TOOLS[package], "true")
    assert system.lines("sjena_missing_window test") == []


def test_a_normal_user_with_everything_installed_passes_without_apt(system):
    _full_egl(system)
    system.add(*(f"usr/lib/x86_64-linux-gnu/{lib}" for lib in WINDOW_LIBS.values()))
    res = system.run("sjena_require_system_packages viewer")
    assert res.returncode == 0 and res.stdout == "" and res.stderr == "", res
    assert system.apt_calls() == []


def test_a_normal_user_missing_egl_is_told_what_to_install(system):
    _full_egl(system, without="libgl1-mesa-dri")
    res = system.run("sjena_require_system_packages")
    assert res.returncode == 2
    assert "sudo apt-get install libgl1-mesa-dri" in res.stderr
    assert system.apt_calls() == []


def test_a_normal_user_missing_window_packages_gets_a_note_and_goes_on(system):
    _full_egl(system)
    res = system.run("sjena_require_system_packages viewer; printf after")
    assert res.returncode == 0 and res.stdout == "after"
    assert "note:" in res.stderr and "libx11-6" in res.stderr
    assert system.apt_calls() == []


def test_root_installs_only_what_is_missing(system):
    system.uid = 0
    _full_egl(system, without="libegl-mesa0")
    res = system.run("sjena_require_system_packages")
    assert res.returncode == 0, res.stderr
    assert system.apt_calls() == [
        "update -qq", "install -y -qq --no-install-recommends libegl-mesa0"]


def test_root_with_everything_installed_runs_no_apt(system):
    system.uid = 0
    _full_egl(system)
    res = system.run("sjena_require_system_packages")
    assert res.returncode == 0 and res.stdout == "", res
    assert system.apt_calls() == []


def test_skip_egl_check(system):
    res = system.run("SJENA_SKIP_EGL_CHECK=1 sjena_require_system_packages")
    assert res.returncode == 0 and system.apt_calls() == []
