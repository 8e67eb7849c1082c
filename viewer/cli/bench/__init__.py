"""``relief bench``: benchmarks report figures, they never pass or fail. Without a
sub-benchmark, the whole suite (``suite.py``); each sub-benchmark is a module of its own
here, with its options (``add_parser``) and its handler (``run``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from viewer.cli import args
from viewer.cli.bench import (
    crowd,
    flicker,
    gpu,
    lod,
    object_bench,
    prewarp,
    reuse,
    sphere,
    suite,
    table1,
    triangles,
)

# In the order --help lists them.
SUB_BENCHES = (prewarp, object_bench, flicker, sphere, gpu, triangles, lod, reuse, crowd, table1)


def add_parser(sub: Any) -> None:
    b = sub.add_parser(
        "bench",
        help="benchmarks (speed and error)",
        description="Benchmarks report figures; they never pass or fail. Without BENCH: the "
        "whole suite — the pre-warp of one face, the paper's Table 1, the sweep of methods "
        "(offset, software, relief-mapping, pom, offset-gpu, and mesh itself with its triangle "
        "count) x shading modes x texture sizes (64..1024) x settings (refinement steps, "
        "mip-maps, tables, offset-map storage, threshold, the peers' steps, view-limited "
        "pre-warp, adaptive grid) along fixed camera paths through the courtyard and the "
        "default scene, each with its median frame time (CPU pre-warp, upload, GPU) and its "
        "error against the mesh ground truth (PSNR, depth RMSE, silhouette), and the flicker "
        "of a distant relief on a slow orbit (see bench flicker).",
    )
    b.add_argument("--quick", action="store_true", help="a sub-minute run of a few settings")
    b.add_argument(
        "--json", dest="suite_json", type=Path, metavar="FILE", help="write every figure as JSON"
    )
    b.add_argument("--csv", type=Path, metavar="FILE", help="write the sweep's rows as CSV")
    b.add_argument(
        "--plots",
        type=Path,
        metavar="DIR",
        help="write time-vs-error.png and time-vs-size.png into DIR (needs matplotlib)",
    )
    b.set_defaults(func=suite.run)
    bsub = b.add_subparsers(dest="bench", metavar="BENCH", parser_class=args.Parser)
    for bench in SUB_BENCHES:
        bench.add_parser(bsub)
