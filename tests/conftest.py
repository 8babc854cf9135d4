import pytest


@pytest.fixture(scope="session")
def renderer():
    """One headless renderer (Mesa llvmpipe in CI) for the whole run."""
    from sjena import Renderer

    r = Renderer()
    yield r
