"""The benchmark's pictures (matplotlib, headless): time against error, and time against
texture size — what a person reads at a glance."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from relief_core.errors import InputError
from relief_core.imageio import write_text
from relief_core.render import registry
from relief_core.tools.sweep import SweepRow

# matplotlib's first colours, one a relief method in the registry's order.
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2")


def method_colors() -> dict[str, str]:
    names = registry.names(relief=True)
    return {m: PALETTE[i % len(PALETTE)] for i, m in enumerate(names)}


MARKERS = {"gouraud": "o", "normal": "s", "reflection": "^", "lightmap": "D", "color": "v"}


def _figure():
    try:
        import matplotlib
    except ImportError:
        raise InputError(
            "--plots", "needs matplotlib: pip install 'relief-viewer[plots]' (./dev has it)"
        ) from None

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    write_text(path, buf.getvalue())


def _plain_ticks(axis) -> None:
    """Log-scale ticks as plain numbers (2, 5, 10, 20), not powers of ten."""
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    fmt = ScalarFormatter()
    fmt.set_scientific(False)
    axis.set_major_formatter(fmt)
    axis.set_minor_formatter(NullFormatter())


def _no_ticks():
    from matplotlib.ticker import NullLocator

    return NullLocator()


def _pareto(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The (time, psnr) points no other point beats on both: faster and more accurate."""
    front, best = [], -np.inf
    for t, q in sorted(points):
        if q > best:
            front.append((t, q))
            best = q
    return front


MESH_COLOR = "#444444"


def _size(row: SweepRow) -> int:
    return row.size


def _triangles(row: SweepRow) -> str:
    n = row.triangles or 0
    return f"{n / 1e6:.1f} M triangles" if n >= 1e6 else f"{n / 1e3:.0f} k triangles"


def time_against_error(rows: list[SweepRow], path: Path, machine: str) -> None:
    rows = [r for r in rows if r.scene == "courtyard"]  # one scene: comparable errors
    plt = _figure()
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for method, color in method_colors().items():
        mine = [r for r in rows if r.method == method and np.isfinite(r.psnr)]
        if not mine:
            continue
        for mode, marker in MARKERS.items():
            pts = [(r.ms, r.psnr) for r in mine if r.mode == mode]
            if pts:
                ax.scatter(*zip(*pts, strict=True), c=color, marker=marker, s=28, alpha=0.75)
        for r in mine:  # each point's texture size (and a changed setting, if any)
            note = f"{r.size}" + ("*" if r.settings else "")
            ax.annotate(note, (r.ms, r.psnr), fontsize=6, xytext=(3, 2), textcoords="offset points")
        # Modes differ in how far their shading is from the truth's; the front compares
        # like with like: mode color, geometry and resampling alone.
        front = _pareto([(r.ms, r.psnr) for r in mine if r.mode == "color"]) or _pareto(
            [(r.ms, r.psnr) for r in mine]
        )
        ax.plot(*zip(*front, strict=True), c=color, lw=1.5, marker="|", ms=10, label=method)
    # The polygon truth has no error against itself: its frame time, a line per size.
    truth = registry.truth()
    for r in sorted((r for r in rows if r.method == truth and r.mode == "color"), key=_size):
        ax.axvline(r.ms, c=MESH_COLOR, lw=0.8, ls=":")
        ax.annotate(
            f"{truth} {r.size}² ({_triangles(r)})",
            (r.ms, 1.0),
            xycoords=("data", "axes fraction"),
            rotation=90,
            fontsize=6,
            va="top",
            ha="right",
            color=MESH_COLOR,
        )
    for mode, marker in MARKERS.items():
        if any(r.mode == mode for r in rows):
            ax.scatter([], [], c="grey", marker=marker, label=mode)
    ax.set_xscale("log")
    _plain_ticks(ax.xaxis)
    ax.set_xlabel("frame time, ms (median; log scale; labels: texture size, * a setting)")
    ax.set_ylabel("colour PSNR against the mesh ground truth, dB")
    ax.set_title(
        f"Speed against error, the courtyard (lines: each method's Pareto front in mode "
        f"color)\n{machine}",
        fontsize=9,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    _save(fig, path)
    plt.close(fig)


def time_against_size(rows: list[SweepRow], path: Path, machine: str) -> None:
    plt = _figure()
    fig, ax = plt.subplots(figsize=(7.5, 5))
    base = [r for r in rows if not r.settings and r.mode == "color" and r.scene == "courtyard"]
    for method, color in [*method_colors().items(), (registry.truth(), MESH_COLOR)]:
        mine = sorted((r for r in base if r.method == method), key=_size)
        if not mine:
            continue
        sizes = [r.size for r in mine]
        ax.plot(sizes, [r.ms for r in mine], c=color, marker="o", label=f"{method}: frame")
        if any(r.prewarp_ms > 0 for r in mine):  # (the CPU pre-warps)
            ax.plot(
                sizes,
                [r.prewarp_ms for r in mine],
                c=color,
                ls="--",
                marker=".",
                label=f"{method}: CPU pre-warp",
            )
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    sizes_seen = sorted({r.size for r in base})
    ax.set_xticks(sizes_seen, [f"{n}²" for n in sizes_seen])
    ax.xaxis.set_minor_locator(_no_ticks())
    _plain_ticks(ax.yaxis)
    ax.set_xlabel("relief texture size (texels per side)")
    ax.set_ylabel("ms (median)")
    ax.set_title(f"Time against texture size (mode color, two reliefs)\n{machine}", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, path)
    plt.close(fig)


def crowd_cost(rows, path: Path, machine: str, flight: str = "over the crowd") -> None:
    """``relief bench crowd``: the CPU side and the draw per frame (medians) against the
    number of objects, log-log, one line a method."""
    plt = _figure()
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for choice in dict.fromkeys(r.choice for r in rows):
        mine = sorted((r for r in rows if r.choice == choice), key=lambda r: r.count)
        n = [r.count for r in mine]
        if any(r.faces > 0 for r in mine):  # (the truth pre-warps no face)
            ax.plot(n, [r.cpu_median_ms for r in mine], "o-", label=f"{choice}: CPU side")
        ax.plot(n, [r.draw_median_ms for r in mine], "s--", label=f"{choice}: draw")
    ax.set_xscale("log")
    ax.set_yscale("log")
    _plain_ticks(ax.xaxis)
    ax.set_xlabel("objects in the crowd")
    ax.set_ylabel("ms per frame (median over the path)")
    ax.set_title(f"A crowd flown through, {flight} ({machine})", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, path)
    plt.close(fig)
