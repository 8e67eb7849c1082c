"""The ``relief`` command line (docs/design.md, "Command line"): ``main.py`` builds the
parser from one module per command — each holds its options (``add_parser``) and its
handler — and ``args.py`` holds what they share.

Each handler imports the engine inside itself, as do the parser's helpers that need it:
numba, moderngl, trimesh and OpenImageIO take seconds to import, and ``relief --help`` or a
bad argument then answers in half a second. (The only function-local imports elsewhere:
trimesh where a model is read, models.py says why, and matplotlib, the optional ``plots``
extra.)"""
