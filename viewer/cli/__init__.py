"""The ``relief`` command line (docs/design.md, "Command line"): ``main.py`` builds the
parser from one module per command — each holds its options (``add_parser``) and its
handler — and what they share is a module each: ``args.py`` the parser, ``arg_types.py``
the argument types, ``option_groups.py`` the option groups and the settings they ask for,
``inputs.py`` the scene and camera from the arguments, ``outputs.py`` what they write.

Each handler imports the engine inside itself, as do the parser's helpers that need it:
numba, moderngl, trimesh and OpenImageIO take seconds to import, and ``relief --help`` or a
bad argument then answers in half a second. (The only function-local imports elsewhere:
trimesh where a model is read, models.py says why, and matplotlib, the optional ``plots``
extra.)"""
