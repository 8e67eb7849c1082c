"""Which rendering methods there are and what each one is: the one list that the settings,
the command line, the panel, the screenshots, the sweep and the benchmarks read.

methods/__init__.py registers the bundled method classes; everything else asks here, by
role, so adding a method is writing its module and registering it. The order of
registration is the order users see.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    from relief_core.render.methods.base import Method

_REGISTERED: dict[str, type[Method]] = {}
M = TypeVar("M", bound="type[Method]")


@dataclass(frozen=True)
class Control:
    """A slider of the panel over one integer RenderSettings field of a method."""

    label: str
    setting: str  # the RenderSettings field it sets
    low: int
    high: int
    tip: str = ""


def register(cls: M) -> M:
    """Make a method class known to every list."""
    if cls.name in _REGISTERED and _REGISTERED[cls.name] is not cls:
        raise ValueError(f"a method named {cls.name!r} is registered already")
    _REGISTERED[cls.name] = cls
    return cls


def unregister(name: str) -> None:
    """Forget a method (for tests that register one of their own)."""
    _REGISTERED.pop(name, None)


def _loaded() -> dict[str, type[Method]]:
    # The bundled methods register when their package is imported, which relief_core.render
    # does (this module cannot: the methods import the settings, which ask it).
    assert _REGISTERED, "relief_core.render.methods registers the bundled methods"
    return _REGISTERED


def method_classes() -> tuple[type[Method], ...]:
    return tuple(_loaded().values())


def method_class(name: str) -> type[Method]:
    try:
        return _loaded()[name]
    except KeyError:
        raise ValueError(f"unknown method {name!r}; methods: {', '.join(names())}") from None


def names(
    *, relief: bool | None = None, screenshots: bool | None = None, sweep: bool | None = None
) -> tuple[str, ...]:
    """The methods' names, in the order users see, with the roles asked for (None: any)."""
    out = []
    for m in _loaded().values():
        if relief is not None and m.relief != relief:
            continue
        if screenshots is not None and m.screenshots != screenshots:
            continue
        if sweep is not None and m.sweep != sweep:
            continue
        out.append(m.name)
    return tuple(out)


def with_control(setting: str) -> tuple[str, ...]:
    """The methods with a control over a RenderSettings field (the ones it changes)."""
    return tuple(
        m.name for m in _loaded().values() if any(c.setting == setting for c in m.controls)
    )


def default() -> str:
    """The method a frame draws unless asked otherwise: the first registered (the paper's)."""
    return next(iter(_loaded()))


def truth() -> str:
    """The method every other is measured against (the polygons the objects were baked
    from)."""
    found = [m.name for m in _loaded().values() if m.truth]
    assert len(found) == 1, f"one method is the truth, not {found}"
    return found[0]


def method_help() -> dict[str, str]:
    return {m.name: m.help for m in _loaded().values()}
