"""CUDA id -> EGL device by PCI address, on fake nvidia-smi output and a fake sysfs tree."""

import subprocess

import pytest

from sjena.errors import GPUError
from sjena.gpu.devices import (
    cuda_visible_devices,
    egl_index_for_cuda,
    egl_pci_bus_ids,
    gpu_egl_devices,
    normalize_pci_bus_id,
    nvidia_gpus,
    parse_nvidia_smi,
)

# Two GPUs whose EGL order is the reverse of CUDA's, plus Mesa's software device.
SMI = "0, GPU-aaaa, 00000000:3B:00.0\n1, GPU-bbbb, 00000000:86:00.0\n"
EGL = [
    {"index": 0, "extensions": "EGL_EXT_device_drm EGL_EXT_device_drm_render_node",
     "drm_device": "/dev/dri/card2", "drm_render_node": "/dev/dri/renderD129"},
    {"index": 1, "extensions": "EGL_EXT_device_drm", "drm_device": "/dev/dri/card1"},
    {"index": 2, "extensions": "EGL_MESA_device_software"},
]


@pytest.fixture
def sysfs(tmp_path):
    """/sys/class/drm/<node>/device symlinks to PCI device folders, as the kernel lays them."""
    root = tmp_path / "sys"
    pci = root / "devices" / "pci0000:00"
    drm = root / "class" / "drm"
    drm.mkdir(parents=True)
    for node, bus in (("card1", "0000:3b:00.0"), ("card2", "0000:86:00.0"),
                      ("renderD129", "0000:86:00.0")):
        (pci / bus).mkdir(parents=True, exist_ok=True)
        (drm / node).mkdir()
        (drm / node / "device").symlink_to(pci / bus)
    return root


def test_pci_bus_ids_normalise():
    assert normalize_pci_bus_id("00000000:3B:00.0") == "0000:3b:00.0"
    assert normalize_pci_bus_id("0000:86:00.0") == "0000:86:00.0"
    assert normalize_pci_bus_id("3b:00.1") == "0000:3b:00.1"
    assert normalize_pci_bus_id("not a bus") is None


def test_parse_nvidia_smi_skips_junk():
    gpus = parse_nvidia_smi(SMI + "No devices were found\n\n")
    assert [(g.index, g.uuid, g.pci_bus_id) for g in gpus] == [
        (0, "GPU-aaaa", "0000:3b:00.0"), (1, "GPU-bbbb", "0000:86:00.0")]


def test_nvidia_gpus_runs_nvidia_smi_and_survives_its_absence():
    def fake(cmd, **kw):
        assert cmd[0] == "nvidia-smi" and "--query-gpu=index,uuid,pci.bus_id" in cmd
        return subprocess.CompletedProcess(cmd, 0, SMI, "")

    def missing(cmd, **kw):
        raise FileNotFoundError(cmd[0])

    def failing(cmd, **kw):
        return subprocess.CompletedProcess(cmd, 9, "", "NVIDIA-SMI has failed")

    assert len(nvidia_gpus(fake)) == 2
    assert nvidia_gpus(missing) is None
    assert nvidia_gpus(failing) is None


def test_egl_devices_placed_by_their_drm_nodes(sysfs):
    # The render node is preferred; card-only devices still resolve; software has no PCI.
    assert egl_pci_bus_ids(EGL, sysfs) == {0: "0000:86:00.0", 1: "0000:3b:00.0"}
    assert gpu_egl_devices(EGL) == [0, 1]


@pytest.mark.parametrize("cuda, egl", [("0", 1), ("1", 0), (0, 1), ("GPU-bbbb", 0)])
def test_cuda_ids_map_across_differing_orders(sysfs, cuda, egl):
    m = egl_index_for_cuda(cuda, gpus=parse_nvidia_smi(SMI), devices=EGL, sysfs=sysfs)
    assert m.matched and m.egl_index == egl
    assert f"EGL device {egl}" in m.reason and m.pci_bus_id in m.reason


def test_uuids_match_where_no_drm_node_is_visible(tmp_path):
    """As in a container on an H100 (driver 580): EGL names no DRM node but has the UUID."""
    egl = [{"index": 0, "extensions": "EGL_EXT_device_persistent_id",
            "device_uuid": "bbbb"},
           {"index": 1, "extensions": "EGL_EXT_device_persistent_id",
            "device_uuid": "AAAA"}]
    for cuda, want in (("0", 1), ("1", 0), ("GPU-bbbb", 0)):
        m = egl_index_for_cuda(cuda, gpus=parse_nvidia_smi(SMI), devices=egl,
                               sysfs=tmp_path / "no-sysfs")
        assert m.matched and m.egl_index == want and "UUID GPU-" in m.reason


def test_unmatched_falls_back_to_the_index_and_says_so(sysfs, tmp_path):
    gpus = parse_nvidia_smi(SMI)
    no_drm = [{"index": 0, "extensions": ""}, {"index": 1, "extensions": ""}]
    m = egl_index_for_cuda("1", gpus=gpus, devices=no_drm, sysfs=sysfs)
    assert not m.matched and m.egl_index == 1 and m.pci_bus_id == "0000:86:00.0"
    assert "no EGL device has its UUID GPU-bbbb or its PCI address" in m.reason
    assert "as is" in m.reason
    m = egl_index_for_cuda("3", gpus=gpus, devices=EGL, sysfs=sysfs)
    assert not m.matched and m.egl_index == 3 and "lists no GPU 3" in m.reason
    m = egl_index_for_cuda("1", gpus=[], devices=EGL, sysfs=sysfs)
    assert not m.matched and m.egl_index == 1 and "nvidia-smi is missing" in m.reason
    empty_sysfs = tmp_path / "empty"
    m = egl_index_for_cuda("0", gpus=gpus, devices=EGL, sysfs=empty_sysfs)
    assert not m.matched and m.egl_index == 0
    with pytest.raises(GPUError, match="GPU-zzzz.*not an index"):
        egl_index_for_cuda("GPU-zzzz", gpus=gpus, devices=EGL, sysfs=sysfs)


def test_cuda_visible_devices():
    assert cuda_visible_devices({}) is None
    assert cuda_visible_devices({"CUDA_VISIBLE_DEVICES": ""}) == []
    assert cuda_visible_devices({"CUDA_VISIBLE_DEVICES": "2, 0"}) == ["2", "0"]


class _FakeContext:
    def __init__(self, version_code):
        self.version_code, self.released = version_code, False

    def release(self):
        self.released = True


@pytest.mark.parametrize("newest, want", [(460, 460), (430, 430), (330, 330)])
def test_a_driver_that_gives_exactly_what_is_asked_is_asked_for_more(monkeypatch, newest,
                                                                      want):
    """NVIDIA's EGL makes a 3.3 context when asked for 3.3 (the H100's sjena info said "3.3.0
    NVIDIA"), which hid the compute pipeline: create_context asks again for newer versions,
    and keeps only the one it returns alive."""
    from sjena.gpu import context

    made = []

    def create(require, **kw):
        if require > newest:
            raise Exception("eglCreateContext failed")
        made.append(_FakeContext(require))
        return made[-1]

    monkeypatch.setattr(context.moderngl, "create_context", create)
    ctx = context.create_context()
    assert ctx.version_code == want and not ctx.released
    assert all(c.released for c in made if c is not ctx)


def test_a_driver_that_gives_its_newest_is_asked_once(monkeypatch):
    from sjena.gpu import context

    calls = []

    def create(require, **kw):
        calls.append(require)
        return _FakeContext(450)  # Mesa: its newest, whatever was asked

    monkeypatch.setattr(context.moderngl, "create_context", create)
    assert context.create_context().version_code == 450 and calls == [330]


@pytest.mark.parametrize("given, env, want", [(1, None, 1), (None, "2", 2)])
def test_device_index_and_sjena_variable_beat_glcontexts_variable(monkeypatch, given, env,
                                                                   want):
    """glcontext lets $GLCONTEXT_DEVICE_INDEX override the device_index it is passed: while
    create_context makes the context, the variable says the device sjena chose, and is put
    back afterwards."""
    from sjena.gpu import context

    seen = []

    def create(require, **kw):
        seen.append((kw.get("device_index"), context.os.environ.get("GLCONTEXT_DEVICE_INDEX")))
        return _FakeContext(450)

    monkeypatch.setattr(context.moderngl, "create_context", create)
    monkeypatch.setenv("GLCONTEXT_DEVICE_INDEX", "3")
    if env is None:
        monkeypatch.delenv("SJENA_EGL_DEVICE", raising=False)
    else:
        monkeypatch.setenv("SJENA_EGL_DEVICE", env)
    assert context.create_context(device_index=given).extra["device_index"] == want
    assert seen == [(want, str(want))]
    assert context.os.environ["GLCONTEXT_DEVICE_INDEX"] == "3"
