"""relief_core — the engine of the relief viewer, importable without a window.

Scene data, the pre-warp maths and kernels, the moderngl renderer (any context),
reference renderers, metrics and benchmarks. Nothing here imports GLFW or ImGui.
"""

from relief_core.errors import InputError

__all__ = ["InputError"]
