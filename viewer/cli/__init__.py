"""The ``relief`` command line (docs/design.md, "Command line"): ``main.py`` builds the
parser from one module per command — each holds its options (``add_parser``) and its
handler — and ``args.py`` holds what they share."""
