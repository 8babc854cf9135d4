"""GPU copies of meshes and textures, uploaded once per object and reused across frames."""

from __future__ import annotations

import weakref

import moderngl
import numpy as np

from ..scene.model import ColorSpace, Mesh, Texture, Wrap

GL_SRGB8_ALPHA8 = 0x8C43
GL_SRGB8 = 0x8C41
#: interleaved vertex layout: position(3) normal(3) uv(2) tangent(4), float32
VERTEX_FORMAT = "3f 3f 2f 4f"
VERTEX_ATTRIBUTES = ("a_position_os", "a_normal_os", "a_uv", "a_tangent_os")


class MeshGPU:
    def __init__(self, ctx: moderngl.Context, mesh: Mesh):
        interleaved = np.hstack([mesh.positions, mesh.normals, mesh.uvs, mesh.tangents]).astype(
            np.float32)
        self.vbo = ctx.buffer(interleaved.tobytes())
        self.ibo = ctx.buffer(mesh.indices.astype(np.uint32).tobytes())
        self.index_count = mesh.indices.size

    def release(self) -> None:
        self.vbo.release()
        self.ibo.release()


class ResourceCache:
    """Maps scene objects to GPU objects. Keys are weak, so GPU memory follows the scene's life."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._meshes: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._textures: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def mesh(self, mesh: Mesh) -> MeshGPU:
        gpu = self._meshes.get(mesh)
        if gpu is None:
            gpu = self._meshes[mesh] = MeshGPU(self.ctx, mesh)
            weakref.finalize(mesh, gpu.release)
        return gpu

    def texture(self, tex: Texture) -> moderngl.Texture:
        gpu = self._textures.get(tex)
        if gpu is None:
            gpu = self._textures[tex] = self._upload(tex)
            weakref.finalize(tex, gpu.release)
        return gpu

    def _upload(self, tex: Texture) -> moderngl.Texture:
        data = tex.data
        comps = data.shape[2]
        internal = None
        if tex.color_space is ColorSpace.SRGB:
            # The sampler decodes sRGB to linear before filtering and mipmapping, which is what
            # makes filtered colour correct; only 3- and 4-channel sRGB formats exist.
            if comps < 3:
                data = np.repeat(data[:, :, :1], 3, axis=2)
                comps = 3
            internal = GL_SRGB8_ALPHA8 if comps == 4 else GL_SRGB8
        # Image row 0 is the top (v = 1); GL's first row is v = 0.
        flipped = np.ascontiguousarray(data[::-1])
        gl_tex = self.ctx.texture(tex.size, comps, flipped.tobytes(), alignment=1,
                                  internal_format=internal)
        gl_tex.repeat_x = gl_tex.repeat_y = tex.wrap is not Wrap.CLAMP
        if tex.mipmaps:
            gl_tex.build_mipmaps()
            gl_tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        else:
            gl_tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        gl_tex.anisotropy = min(tex.anisotropy, self.ctx.max_anisotropy)
        return gl_tex
