"""The soak: many frames through every mode and method, and the leak detectors it uses."""

from __future__ import annotations

import json
from pathlib import Path

from helpers import relief

from relief_core.render import MODES, create_context, registry
from relief_core.tools.soak import RSS_GROWTH_LIMIT, live_gl_objects


def test_many_frames_hold_memory_gl_objects_and_no_nan(tmp_path: Path) -> None:
    """100 frames after a warm-up of every configuration and 150 frames of the path (610 in
    all: 60 s here on 2026-12-22, four minutes before a depth scale kept each face's contour;
    `relief soak` runs 10,000 after 800 by default). Measured: resident memory +0.3 % over
    the 100 (−0.5 % over 200 after 300)."""
    out = tmp_path / "soak.json"
    args = ("--frames", "100", "--warmup", "150", "--size", "96x72", "--json", str(out))
    r = relief("soak", *args, timeout=900)
    data = json.loads(out.read_text())
    assert r.returncode == 0, r.stderr + r.stdout
    assert data["frames"] == 100 and data["configurations"] == len(MODES) * len(registry.names())
    assert data["nan_frames"] == 0 and data["problems"] == []
    assert data["rss_growth"] <= RSS_GROWTH_LIMIT
    assert data["gl_objects_end"] == data["gl_objects_after_warmup"]
    assert data["gl_objects_end"]["dropped unreleased"] == 0


def test_the_leak_detector_sees_a_dropped_texture() -> None:
    ctx = create_context()
    ctx.gc_mode = "context_gc"
    before = live_gl_objects(ctx)
    kept = ctx.texture((2, 2), 4)
    assert live_gl_objects(ctx)["texture"] == before["texture"] + 1
    kept.release()
    assert live_gl_objects(ctx) == before

    def leak() -> None:
        ctx.buffer(reserve=16)  # dropped without release()

    leak()
    assert live_gl_objects(ctx)["dropped unreleased"] == before["dropped unreleased"] + 1
    ctx.release()
