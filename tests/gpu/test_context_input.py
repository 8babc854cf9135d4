"""Bad input to the GPU context helpers (sjena.gpu.context): the device index, its environment
variables, the backend and gpu_info's context, checked before any context is made."""

import numpy as np
import pytest

from sjena import InputError, Renderer
from sjena.gpu import context


def _no_context(*args, **kwargs):
    raise AssertionError("a context was created before the arguments were checked")


class _FakeContext:
    """What moderngl.create_context returns, as far as create_context looks: a 4.5 context."""

    version_code = 450

    def __init__(self, require=None, **kwargs):
        self.extra = None

    def release(self):
        pass


@pytest.mark.parametrize(("device_index", "message"), [
    (1.7, "got 1.7"), (True, "got True"), ([0], r"got \[0\]"), (-1, "got -1"), ("0", "got '0'"),
])
def test_device_index_must_be_a_non_negative_integer(monkeypatch, device_index, message):
    monkeypatch.setattr(context.moderngl, "create_context", _no_context)
    with pytest.raises(InputError, match="^device_index: expected a non-negative integer, "
                                         + message):
        Renderer(device_index=device_index)


def test_device_index_environment_variables_are_checked(monkeypatch):
    monkeypatch.delenv(context.ENV_DEVICE, raising=False)
    monkeypatch.setenv("GLCONTEXT_DEVICE_INDEX", "seven")
    with pytest.raises(InputError, match="^GLCONTEXT_DEVICE_INDEX: expected a non-negative "
                                         "integer, got 'seven'"):
        context.create_context()
    monkeypatch.setenv("GLCONTEXT_DEVICE_INDEX", "3")  # read as glcontext reads it
    monkeypatch.setattr(context.moderngl, "create_context", _FakeContext)
    assert context.create_context().extra["device_index"] == 3
    assert context.create_context(device_index=np.int64(2)).extra["device_index"] == 2


@pytest.mark.parametrize("backend", [5, "bogus", ""])
def test_create_context_checks_its_backend(monkeypatch, backend):
    monkeypatch.setattr(context.moderngl, "create_context", _no_context)
    with pytest.raises(InputError, match=f"^backend: expected 'egl' or None, got {backend!r}"):
        context.create_context(backend=backend)


def test_gpu_info_wants_a_context(renderer):
    with pytest.raises(InputError, match="^ctx: expected a moderngl.Context, got NoneType"):
        context.gpu_info(None)
    assert context.gpu_info(renderer.ctx).max_texture_size > 0
