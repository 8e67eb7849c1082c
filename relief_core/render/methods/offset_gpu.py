"""Method ``offset-gpu``: the same offset map as ``offset``, pre-warped on the GPU by
compute shaders (render/gpu_prewarp.py) straight into the texture the fragment shader
reads — nothing is uploaded. Without OpenGL 4.3 it pre-warps on the CPU, and says so."""

from __future__ import annotations

import sys

import moderngl

from relief_core.cpu_prewarp import Warped, Workspace, rescued_by_default
from relief_core.padded_samples import offset_samples
from relief_core.render.face_threads import Job
from relief_core.render.gpu_prewarp import GpuPrewarp, compute_supported
from relief_core.render.methods.base import threshold
from relief_core.render.methods.prewarped import Offset
from relief_core.render.relief_gpu import Face
from relief_core.render.settings import RenderSettings


class OffsetGpu(Offset):
    name = "offset-gpu"
    help = (
        "the offset map pre-warped on the GPU by compute shaders (the step the paper hoped "
        "for), nothing uploaded"
    )
    # Its pictures are offset's (tests/test_gpu_prewarp.py compares the two maps): the
    # screenshots and the sweep take offset alone.
    screenshots = False
    sweep = False

    def __init__(self, ctx: moderngl.Context) -> None:
        super().__init__(ctx)
        self._gpu: GpuPrewarp | None = None
        self.note = ""  # why it pre-warps on the CPU, if it does

    def _compute(self) -> GpuPrewarp | None:
        """The compute-shader pre-warp, or None (and one line saying so) without GL 4.3."""
        if self._gpu is None and not self.note:
            if compute_supported(self.ctx):
                self._gpu = GpuPrewarp(self.ctx)
            else:
                self.note = (
                    f"offset-gpu: compute shaders need OpenGL 4.3, this context has "
                    f"{self.ctx.version_code / 100:.1f}; pre-warping on the CPU instead"
                )
                print(f"relief: {self.note}", file=sys.stderr)
        return self._gpu

    def prepare_prewarp(self, face: Face, settings: RenderSettings) -> Job | None:
        if self._compute() is None:
            return super().prepare_prewarp(face, settings)  # (the CPU's, as offset's)
        return None  # (compute passes: on the context's thread)

    def prewarp(self, face: Face, settings: RenderSettings, workspace: Workspace) -> Warped | None:
        compute = self._compute()
        if compute is None:
            return super().prewarp(face, settings, workspace)
        gpu, relief = face.gpu, face.relief
        samples = gpu.samples_buffer(
            face.level_key, lambda: offset_samples(relief.depth, relief.mask, relief.contour)
        )
        key = self.plane_key(())
        target = gpu.planes.setdefault(key, [gpu.stream(0, 4)])[0]
        h, w = relief.depth.shape
        thr = threshold(relief, settings)
        transposed = compute.run(
            samples,
            (h + 2, w + 2),
            face.fw,
            face.plan,
            thr,
            target,
            rescue=settings.rescue and rescued_by_default(thr),
        )
        if self.step_brims(face, settings):
            compute.step_brims(target, gpu.depth_texture(), thr)
        return Warped(planes=[], transposed=transposed)

    def finish_prewarp(self) -> None:
        """Wait for the compute passes: the GPU's pre-warp is the stage's time."""
        self.ctx.finish()

    def release(self) -> None:
        super().release()
        if self._gpu is not None:
            self._gpu.release()
