"""The rendering methods, one module per family, each behind methods.base.Method:

  prewarped.py   offset, software   the paper: the CPU pre-warps, the GPU draws
  offset_gpu.py  offset-gpu         the offset map pre-warped by compute shaders
  peers.py       relief-mapping, pom  per-pixel ray marching, no pre-warp
  mesh.py        mesh               the polygon ground truth

To add one: subclass Method in a module here, list it in FAMILIES and its name in
settings.METHODS (the order users see).
"""

from __future__ import annotations

import moderngl

from relief_core.render.methods.base import Method
from relief_core.render.methods.mesh import MeshTruth
from relief_core.render.methods.offset_gpu import OffsetGpu
from relief_core.render.methods.peers import Pom, ReliefMapping
from relief_core.render.methods.prewarped import Offset, Software
from relief_core.render.settings import METHODS

FAMILIES: tuple[type[Method], ...] = (Offset, Software, MeshTruth, ReliefMapping, Pom, OffsetGpu)
assert tuple(m.name for m in FAMILIES) == METHODS, "settings.METHODS lists every method"
METHOD_HELP = {m.name: m.help for m in FAMILIES}


def make_methods(ctx: moderngl.Context) -> dict[str, Method]:
    """One instance of every method for a context (each holds its own GL objects)."""
    return {m.name: m(ctx) for m in FAMILIES}


__all__ = ["FAMILIES", "METHOD_HELP", "Method", "make_methods"]
