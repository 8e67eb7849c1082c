"""Adding a method is writing its module and registering it: a throwaway method, registered
here, is offered by the command line, the panel, the screenshots and the sweep, and draws."""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from test_panel import frame, make_state, ui  # noqa: F401  (ui: the panel's ImGui fixture)

from relief_core.imageio import read_image
from relief_core.render import RenderSettings, registry
from relief_core.render.methods import Method
from relief_core.render.registry import Control
from relief_core.tools import screenshots, sweep
from relief_core.tools.paths import SCENES
from viewer.cli.main import build_parser, main


class Throwaway(Method):
    """Draws no relief face: the frame is the scene's background and its [[mesh]]es."""

    name = "throwaway"
    help = "a method that draws nothing of the reliefs (a test's)"
    controls = (Control("throwaway steps", "march_steps", 1, 9),)


@pytest.fixture
def throwaway() -> Iterator[str]:
    registry.register(Throwaway)
    try:
        yield Throwaway.name
    finally:
        registry.unregister(Throwaway.name)


def _choices(parser: argparse.ArgumentParser, command: str, flag: str) -> list[str]:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    action = next(a for a in sub.choices[command]._actions if flag in a.option_strings)
    return list(action.choices or [])


def test_a_registered_method_is_offered_by_the_command_line(throwaway: str) -> None:
    parser = build_parser()
    for command in ("render", "view", "compare"):
        assert throwaway in _choices(parser, command, "--method"), command
    assert throwaway in _choices(parser, "compare", "--vs")
    assert RenderSettings(method=throwaway).method == throwaway
    registry.unregister(throwaway)
    assert throwaway not in _choices(build_parser(), "render", "--method")
    with pytest.raises(ValueError, match="unknown method 'throwaway'"):
        RenderSettings(method=throwaway)


def test_a_registered_method_is_in_the_screenshots_and_the_sweep(throwaway: str) -> None:
    assert {c.method for c in screenshots.cases()} >= {throwaway, "offset", "mesh"}
    quick = {c.method for c in sweep.plan(quick=True).configs}
    full = [c for c in sweep.plan(quick=False).configs if c.method == throwaway]
    assert throwaway in quick
    assert {c.mode for c in full} == {"color", "normal", "reflection"}
    # Its control is a sweep of its own, as the peers' search steps are.
    assert throwaway in registry.with_control("march_steps")
    assert any(dict(c.settings).get("march_steps") for c in full)


def test_a_registered_method_is_on_the_panel_with_its_controls(ui, throwaway: str) -> None:  # noqa: F811
    st = make_state()
    for _ in range(2):
        frame(st)
    assert f"method:{throwaway}" in st.rects
    assert "march_steps" not in st.rects  # offset's controls: its refinement
    st.settings.method = throwaway
    st.rects.clear()
    frame(st)
    assert "march_steps" in st.rects and "offset_refine" not in st.rects


def test_a_registered_method_draws(throwaway: str, tmp_path: Path) -> None:
    """Rendered through the command line: the reliefs are not drawn (the method draws
    none), the floor and the sky are — as the offset method draws them where it has no
    relief, which the two pictures' unchanged pixels show."""
    scene = SCENES["default"]
    for method in (throwaway, "offset"):
        out = tmp_path / f"{method}.png"
        assert (
            main(["render", str(scene), "--out", str(out), "--size", "96x64", "--method", method])
            == 0
        )
    mine = read_image(tmp_path / "throwaway.png").pixels
    offset = read_image(tmp_path / "offset.png").pixels
    same = np.all(np.abs(mine - offset) <= 1.5 / 255, axis=2)
    assert 0.2 < same.mean() < 0.98  # the floor and sky alike, the objects gone
