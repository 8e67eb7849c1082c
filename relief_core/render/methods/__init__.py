"""The rendering methods, one module per family, each behind methods.base.Method:

  prewarped.py   offset, software   the paper: the CPU pre-warps, the GPU draws
  mesh.py        mesh               the polygon ground truth
  peers.py       relief-mapping, pom  per-pixel ray marching, no pre-warp
  offset_gpu.py  offset-gpu         the offset map pre-warped by compute shaders

To add one: subclass Method in a module here, say what it is (its ClassVars: relief, truth,
screenshots, sweep, controls) and register it below. The command line, the panel, the
screenshots, the sweep and the benchmarks take it from the registry, in the order below.
"""

from __future__ import annotations

from relief_core.render.methods.base import Method
from relief_core.render.methods.mesh import MeshTruth
from relief_core.render.methods.offset_gpu import OffsetGpu
from relief_core.render.methods.peers import Pom, ReliefMapping
from relief_core.render.methods.prewarped import Offset, Software
from relief_core.render.registry import register

for _family in (Offset, Software, MeshTruth, ReliefMapping, Pom, OffsetGpu):
    register(_family)

__all__ = ["Method"]
