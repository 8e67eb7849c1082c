"""The screenshot regression suite: every bundled scene × mode × method × named view
against its reference, and proof that it notices a one-texel shift of the offset map."""

from __future__ import annotations

import numpy as np

from relief_core.cpu_prewarp import Prewarper
from relief_core.tools import paths
from relief_core.tools import screenshots as shots


def test_every_screenshot_matches_its_reference() -> None:
    failures, tol, total = shots.check()
    assert total == len(shots.cases()) == 3 * 4 * 5 * 5
    assert not failures, (
        f"{len(failures)} screenshot(s) changed ({'strict' if tol == shots.STRICT else 'loose'} "
        f"tolerance; pictures in {paths.FAILURE_DIR}): {failures[:5]}"
    )


def test_a_one_texel_shift_of_the_offset_map_fails(monkeypatch, tmp_path) -> None:
    real_run = Prewarper.run

    def shifted(self, *args, **kwargs):
        warped = real_run(self, *args, **kwargs)
        if self.planes == [[0, 1, 2, -1]]:  # the offset map: one texel along the canvas
            p = warped.planes[0]
            p[...] = np.roll(p, 1, axis=1)
        return warped

    monkeypatch.setattr(Prewarper, "run", shifted)
    selected = [c for c in shots.cases() if c.method == "offset" and c.mode == "color"]
    caught = 0
    for case, image in shots.render_all(selected):
        ref = shots.read_reference(case)
        assert ref is not None
        caught += not shots.compare(image, ref, shots.STRICT).ok
    assert caught >= 0.75 * len(selected), f"only {caught} of {len(selected)} noticed"
