"""Where the checkout keeps what the tools and the viewer use: the bundled scenes
(assets/), the screenshot references and the README's pictures (screenshots/). One place:
everything else asks here. They live in the repository, not in an installed package."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]  # the checkout: relief_core/tools/ is two below
ASSETS = ROOT / "assets"
SCREENSHOTS = ROOT / "screenshots"
REFERENCE_DIR = SCREENSHOTS / "reference"
FAILURE_DIR = ROOT / "test-artifacts" / "screenshots"

# The bundled scenes by name, and the objects baked from the bundled meshes.
SCENES = {
    "default": ASSETS / "default" / "scene.toml",
    "courtyard": ASSETS / "courtyard" / "scene.toml",
    "highlights": ASSETS / "highlights" / "scene.toml",
}
OBJECTS = {name: ASSETS / "objects" / name / "object.toml" for name in ("figure", "blob")}
DEFAULT_SCENE = SCENES["default"]


def bundled_scene_files() -> list[Path]:
    """Every bundled scene and object file, for the viewer's scene picker."""
    return sorted(ASSETS.glob("*/scene.toml")) + sorted(ASSETS.glob("objects/*/object.toml"))


def missing_assets_hint() -> str:
    """What an installed user without the checkout is told (relief view without SCENE)."""
    return (
        f"the bundled scenes live in the repository's assets/ folder ({ASSETS} is missing): "
        "clone the repository and run ./dev view there, or pass a SCENE file"
    )
