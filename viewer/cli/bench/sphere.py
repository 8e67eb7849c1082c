"""``relief bench sphere``: relief objects against their meshes from every direction."""

from __future__ import annotations

import argparse
from typing import Any

from relief_core.tools import paths
from viewer.cli import arg_types, outputs
from viewer.cli.bench import common as c


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "sphere",
        help="relief objects against their meshes from every direction, by every method",
        description="The bundled figure and blob, four meshes made here (a teapot, a torus "
        "through a sphere, a table, a rough blob) and five textured models (tools/textured.py; "
        "each also baked from one colour per vertex, against the textured truth), baked with "
        "--layers per face, rendered from --count directions around each (the 26 of the view "
        "cube and eye-level rings at 0, 5, 10 and 15 degrees) by each method and by `mesh`: "
        "the mean and worst fractions of missing, extra and wrong-depth pixels (over two "
        "texels off), the speckles, colour PSNR, and the median frame time.",
    )
    p.add_argument(
        "--count",
        type=arg_types.sphere_count,
        default=50,
        metavar="N",
        help="directions (default 50)",
    )
    p.add_argument(
        "--size",
        type=arg_types.ranged(int, 16, 2048),
        default=256,
        metavar="N",
        help="view size in pixels (default 256)",
    )
    p.add_argument(
        "--layers",
        type=arg_types.layers,
        default=None,
        metavar="N|auto",
        help="layers per face of the models baked here (default auto, the bake's default)",
    )
    p.add_argument(
        "--methods",
        type=c.methods,
        metavar="M,...",
        help="methods to measure (default offset,software,offset-gpu,relief-mapping,pom)",
    )
    c.json_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from relief_core.tools.bench import bench_sphere, sphere_table

    c.json_folder(args)
    rows, gl = bench_sphere(
        list(paths.OBJECTS.items()),
        args.count,
        args.size,
        args.layers,
        args.methods,
        outputs.Progress("sphere"),
    )
    print("\n".join(sphere_table(rows, args.count, args.size, gl)))
    if args.json is not None:
        c.write_rows(args.json, gl, rows)
    return 0
