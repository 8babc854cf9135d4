"""The interactive viewer (`sjena view`): a GLFW window with a Dear ImGui panel, showing scenes
through the library's one :class:`~sjena.Renderer`.

Modules: :mod:`.app` (window and loop), :mod:`.camera` (orbit/fly controller), :mod:`.controls`
(key bindings and input handling), :mod:`.panel` (the ImGui UI), :mod:`.fields` (settings
discovered from the dataclasses), :mod:`.state` (what the UI edits), :mod:`.present` (offscreen
rendering and the copy into the window). Needs the ``viewer`` extra (glfw, imgui-bundle); see
docs/viewer.md.
"""

from .app import ViewerOptions, run

__all__ = ["ViewerOptions", "run"]
