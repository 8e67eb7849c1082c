"""The one error type that means "bad input": the command line turns it into one
line on stderr and exit status 2."""

from __future__ import annotations


class InputError(Exception):
    """Bad input from a user: a file, a key or a value.

    ``where`` names what is wrong (a path, ``scene.toml: relief[1].origin``, ``--size``),
    ``what`` says how. ``str()`` is the single line the command line prints.
    """

    def __init__(self, where: str, what: str) -> None:
        super().__init__(f"{where}: {what}")
        self.where = where
        self.what = what

    def __reduce__(self) -> tuple[type[InputError], tuple[str, str]]:
        # Raised in a process of its own (a model's bake before the window opens), it
        # reaches the command line whole.
        return (InputError, (self.where, self.what))
