"""The numbers that the Python side and the shaders must agree on, in one table: texture
units, storage-buffer and image bindings, and the codes the shaders switch on.

programs.shader_source writes every entry of ``defines()`` as a ``#define`` after each
shader's ``#version`` line, so a .glsl file names them (``BIND_SAMPLES``,
``LAYOUT_COLOR_NORMAL``, ``PEER_POM``, ``MODE_REFLECTION``) and never repeats a number.
"""

from __future__ import annotations

# The shading modes, in the order of their codes (u_mode is the index here; shading.py
# says what each is).
MODES = ("color", "gouraud", "normal", "reflection", "lightmap")

# --- texture units of a relief face's draw (samplers are set to these by uniform) ---------
UNIT_WARPED = 0  # the face's pre-warp (an offset map, software's first image); the peers' depth
UNIT_COLOR = 1  # the colour map (software: its second image)
UNIT_NORMAL = 2
UNIT_ENVIRONMENT = 3  # the reflection's cube map
UNIT_LIGHT_DIFFUSE = 4  # the light map's cube maps (paper §4.5)
UNIT_LIGHT_SPECULAR = 5
UNIT_REFINE_DEPTH = 6  # the height field that the offset refinement steps against
# A mesh's material (its program's unit 0 is the caller's).
UNIT_MATERIAL_BASE = 1
UNIT_MATERIAL_NORMAL = 2

# --- the GPU pre-warp's storage buffers and its image (gpu_prewarp.py, prewarp_*.comp) ----
BIND_SAMPLES = 0  # the face's (u_s, v_s, d) samples
BIND_INTER = 1  # the first pass's intermediate image: u, v, d, pos2, coverage
BIND_LOST = 2  # samples the first pass lost, for the rescue
BIND_LOST_COUNT = 3
BIND_NEAREST = 4  # per canvas texel, the rescued sample nearest the eye
BIND_LINES = 5  # the source lines the first pass walks
# The walk's record of who wrote each position: the rows pass writes it per walked line
# (Who), the columns pass per canvas texel (CameFrom); the two never run at once.
BIND_WHO = 6
BIND_CAME_FROM = 6
BIND_RUNS_ON = 7  # whether a canvas texel's run goes on to the next (the links)
BIND_BRIMS = 8  # per canvas texel, the step brim it takes (step_brims.py)
IMAGE_OFFSET_MAP = 0  # the offset map, as an image the compute passes write

# --- codes the shaders switch on ----------------------------------------------------------
# relief_software.frag.glsl: what its two pre-warped images hold (u_layout).
LAYOUT_COLOR = 0  # u_image (r, g, b, coverage), u_extra d
LAYOUT_COLOR_NORMAL = 1  # u_image (r, g, b, coverage), u_extra (nx, ny, nz, d)
LAYOUT_NORMAL = 2  # u_image (nx, ny, nz, coverage), u_extra d: the normals alone
# relief_march.frag.glsl: which peer marches (u_peer).
PEER_RELIEF_MAPPING = 0  # a linear search, then a binary one
PEER_POM = 1  # parallax occlusion mapping: steps by N·V, then a linear intersection
# material.glsl: how a mesh's texture coordinates wrap, per axis (u_base_wrap).
WRAP_CODES = {"repeat": 0, "mirror": 1, "clamp": 2}


def defines() -> dict[str, int]:
    """Every constant a shader may name: the table above, a MODE_ per shading mode and a
    WRAP_ per wrap."""
    table = {k: v for k, v in globals().items() if k.isupper() and isinstance(v, int)}
    table |= {f"MODE_{m.upper()}": i for i, m in enumerate(MODES)}
    return table | {f"WRAP_{w.upper()}": i for w, i in WRAP_CODES.items()}
