"""``relief bench``: benchmarks report figures, they never pass or fail. Without a
sub-benchmark, the whole suite; each sub-benchmark has its options and handler here."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from relief_core.errors import InputError
from relief_core.tools import paths
from viewer.cli import args as a


def _methods(text: str) -> tuple[str, ...]:
    from relief_core.render.settings import METHODS

    names = tuple(m.strip() for m in text.split(",") if m.strip())
    bad = [m for m in names if m not in METHODS or m == "mesh"]
    if not names or bad:
        raise argparse.ArgumentTypeError(
            f"expected relief methods from {', '.join(m for m in METHODS if m != 'mesh')}, "
            f"got {text!r}"
        )
    return names


def _crowd_counts(text: str) -> tuple[int, ...]:
    """Crowd sizes like 1,8,64: each in 1..1024, ascending."""
    try:
        out = tuple(int(p) for p in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected counts like 1,8,64, got {text!r}") from None
    if not all(1 <= n <= 1024 for n in out) or list(out) != sorted(out):
        raise argparse.ArgumentTypeError(f"counts must be ascending, each in 1..1024: {text!r}")
    return out


def _counts(text: str) -> tuple[int, ...]:
    """Triangle counts like 10k,100k,1M: each in 100..20M, ascending."""
    scale = {"k": 1_000, "m": 1_000_000}
    out = []
    for part in (p.strip().lower() for p in text.split(",")):
        try:
            n = int(float(part[:-1]) * scale[part[-1]]) if part[-1:] in scale else int(part)
        except (ValueError, IndexError):
            raise argparse.ArgumentTypeError(
                f"expected counts like 10k,100k,1M, got {text!r}"
            ) from None
        if not 100 <= n <= 20_000_000:
            raise argparse.ArgumentTypeError(f"each count must lie in 100..20M, got {part!r}")
        out.append(n)
    if out != sorted(out):
        raise argparse.ArgumentTypeError(
            f"counts must ascend (the last is the truth), got {text!r}"
        )
    return tuple(out)


def _json_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")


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
    b.set_defaults(func=_suite)
    bsub = b.add_subparsers(dest="bench", metavar="BENCH", parser_class=a.Parser)

    bp = bsub.add_parser(
        "prewarp",
        help="time the CPU pre-warp of one N² face",
        description="Median time to pre-warp one N² face into its offset map "
        "(both passes), beside one plain copy of an array of its output's size.",
    )
    bp.add_argument(
        "--size", type=a.ranged(int, 1, 8192), default=256, metavar="N", help="face size (256)"
    )
    bp.add_argument("--runs", type=a.runs, default=50, help="timed runs (default 50)")
    _json_option(bp)
    bp.set_defaults(func=_prewarp)

    bo = bsub.add_parser(
        "object",
        help="time pre-warp + upload of a relief object",
        description="Median CPU pre-warp + upload per frame of an object seen "
        "from a corner direction (three faces), with and without the rescue of "
        "what pass 1 loses, split into its stages (pass 1, pass 2, the rescue's "
        "drawing, upload), and the enlarged canvases' size against the faces' "
        "textures.",
    )
    bo.add_argument(
        "scene",
        type=Path,
        nargs="?",
        default=None,
        help="a scene with one object (default: the blob)",
    )
    bo.add_argument("--runs", type=a.runs, default=30, help="timed frames (default 30)")
    _json_option(bo)
    bo.set_defaults(func=_object)

    bf = bsub.add_parser(
        "flicker",
        help="shimmer of a distant relief on a slow orbit, per method, mip-maps on and off",
        description="The courtyard seen from three times its starting distance while the "
        "camera turns a quarter of a degree a frame: the mean absolute change of a pixel's "
        "colour from one frame to the next (of 255, where both frames have surface), per "
        "method with mip-mapped reads and without. `mesh` is what a textured polygon does.",
    )
    bf.add_argument(
        "--frames", type=a.ranged(int, 2, 1000), default=24, metavar="N", help="frames (default 24)"
    )
    bf.add_argument(
        "--size", type=a.size, default=(256, 256), metavar="WxH", help="view (default 256x256)"
    )
    _json_option(bf)
    bf.set_defaults(func=_flicker)

    bsp = bsub.add_parser(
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
    bsp.add_argument(
        "--count", type=a.sphere_count, default=50, metavar="N", help="directions (default 50)"
    )
    bsp.add_argument(
        "--size",
        type=a.ranged(int, 16, 2048),
        default=256,
        metavar="N",
        help="view size in pixels (default 256)",
    )
    bsp.add_argument(
        "--layers",
        type=a.layers,
        default=None,
        metavar="N|auto",
        help="layers per face of the models baked here (default auto, the bake's default)",
    )
    bsp.add_argument(
        "--methods",
        type=_methods,
        metavar="M,...",
        help="methods to measure (default offset,software,offset-gpu,relief-mapping,pom)",
    )
    _json_option(bsp)
    bsp.set_defaults(func=_sphere)

    bg = bsub.add_parser(
        "gpu",
        help="CPU offset vs offset-gpu, and view-limited pre-warping of a close-up",
        description="In one run: the CPU offset method against offset-gpu (compute-shader "
        "pre-warp) per frame on the Table 1 scene and on a 1024² wall, and a close-up of "
        "that wall with and without view-limited pre-warping (medians).",
    )
    bg.add_argument("--runs", type=a.runs, default=20, help="timed frames per row (default 20)")
    _json_option(bg)
    bg.set_defaults(func=_gpu)

    btr = bsub.add_parser(
        "triangles",
        help="does a relief object's frame depend on its model's size? offset against mesh",
        description="The checker body (a textured lathe, 1024² map) made at each --counts "
        "size, written as GLB and baked with the defaults: the bake's time and peak memory, "
        "then frames of offset and mesh at --size (medians of --runs, CPU pre-warp + upload + "
        "draw) and each one's colour PSNR and depth RMSE against the largest mesh.",
    )
    btr.add_argument(
        "--counts",
        type=_counts,
        default="10k,100k,1M,4M",
        metavar="N,...",
        help="triangle counts, 10k / 1M style (default 10k,100k,1M,4M)",
    )
    btr.add_argument(
        "--size", type=a.size, default=(1280, 720), metavar="WxH", help="view (default 1280x720)"
    )
    btr.add_argument("--runs", type=a.runs, default=5, help="timed frames each (default 5)")
    _json_option(btr)
    btr.set_defaults(func=_triangles)

    bl = bsub.add_parser(
        "lod",
        help="levels of detail: cost and error as the view moves away, per choice",
        description="The courtyard and the bundled figure and blob from 1, 2, 4 and 8 times "
        "their starting distance at --size, with each level-of-detail choice (no levels; the "
        "'sheet' rule at 1, 2 and 4 canvas texels a pixel, the 'any' rule at 1 and 4): "
        "the CPU side (pre-warp + upload, median of --runs), colour PSNR against the "
        "full-resolution warp and against the mesh, the silhouette against the mesh, and "
        "the flicker of a pixel on a slow orbit.",
    )
    bl.add_argument(
        "--size", type=a.size, default=(1280, 720), metavar="WxH", help="view (default 1280x720)"
    )
    bl.add_argument("--runs", type=a.runs, default=3, help="timed frames each (default 3)")
    _json_option(bl)
    bl.set_defaults(func=_lod)

    bre = bsub.add_parser(
        "reuse",
        help="pre-warps kept across frames: cost, flicker and error per tolerance",
        description="Slow orbits (a quarter of a degree a frame) of the courtyard from afar "
        "and of the bundled scene from 1, 2 and 4 times its starting distance, with each "
        "tolerance of reuse (none, 0, 0.25, 0.5 and 1 pixel): the CPU side a frame "
        "(face views + pre-warp + upload, median), the share of faces that kept their warp, "
        "the flicker of a pixel from frame to frame beside the mesh's own, and colour PSNR "
        "against the mesh.",
    )
    bre.add_argument(
        "--size", type=a.size, default=(640, 360), metavar="WxH", help="view (default 640x360)"
    )
    bre.add_argument(
        "--frames", type=a.frames, default=24, metavar="N", help="frames an orbit (default 24)"
    )
    _json_option(bre)
    bre.set_defaults(func=_reuse)

    bc = bsub.add_parser(
        "crowd",
        help="N copies of the bundled objects flown through: cost against N and pixels",
        description="N copies of the bundled figure and blob (--counts) at seeded positions "
        "and turns on a floor, flown through on a fixed path at --size in normal mode: per "
        "frame the CPU side (face views + pre-warp + upload) and the draw, median and worst, "
        "of offset, offset with levels of detail, offset keeping warps within half a pixel "
        "and mesh, the faces drawn and the pixels covered, and "
        "how the CPU side grows with N (the slope of log ms against log N). With the plots "
        "extra, --plot writes ms against N.",
    )
    bc.add_argument(
        "--counts",
        type=_crowd_counts,
        default="1,8,64,256",
        metavar="N,...",
        help="crowd sizes (default 1,8,64,256; 256 takes minutes here)",
    )
    bc.add_argument(
        "--size", type=a.size, default=(1280, 720), metavar="WxH", help="view (default 1280x720)"
    )
    bc.add_argument("--frames", type=a.runs, default=5, help="frames along the path (default 5)")
    bc.add_argument("--plot", type=Path, metavar="FILE.png", help="also plot ms against N")
    _json_option(bc)
    bc.set_defaults(func=_crowd)

    bt = bsub.add_parser(
        "table1",
        help="the paper's Table 1: software vs offset, gouraud vs reflection",
        description="Frames per second of the paper's Table 1 scene (two 256² relief "
        "textures: the courtyard) for software and offset (hardware-assisted) in gouraud and "
        "reflection, all four measured in the same run (medians), printed beside the paper's "
        "figures with the ratios and the per-stage breakdown.",
    )
    bt.add_argument(
        "scene", type=Path, nargs="?", default=None, help="scene (default: the courtyard)"
    )
    bt.add_argument("--runs", type=a.runs, default=30, help="timed rounds (default 30)")
    bt.add_argument(
        "--size",
        type=a.size,
        default=(512, 512),
        metavar="WxH",
        help="image size (default 512x512)",
    )
    _json_option(bt)
    bt.set_defaults(func=_table1)


def _json_folder(args: argparse.Namespace) -> None:
    if args.json is not None:
        a.folder_of(args.json, "--json")


def _prewarp(args: argparse.Namespace) -> int:
    from relief_core.tools.bench import bench_prewarp, prewarp_line

    _json_folder(args)
    r = bench_prewarp(args.size, args.runs)
    print(prewarp_line(r, args.runs))
    if args.json is not None:
        a.write_json(args.json, r.as_json())
    return 0


def _object(args: argparse.Namespace) -> int:
    from relief_core.tools.bench import bench_object, object_lines

    _json_folder(args)
    scene = args.scene or paths.OBJECTS["blob"]
    o = bench_object(scene, args.runs)
    print("\n".join(object_lines(o, scene, args.runs)))
    if args.json is not None:
        a.write_json(args.json, o.as_json())
    return 0


def _flicker(args: argparse.Namespace) -> int:
    from relief_core.tools.sweep import flicker_table, run_flicker

    _json_folder(args)
    rows = run_flicker(args.frames, args.size)
    print("\n".join(flicker_table(rows)))
    if args.json is not None:
        a.write_json(args.json, {"flicker": [r.as_json() for r in rows]})
    return 0


def _sphere(args: argparse.Namespace) -> int:
    from relief_core.tools.bench import SPHERE_METHODS, bench_sphere, sphere_table

    _json_folder(args)
    rows, gl = bench_sphere(
        list(paths.OBJECTS.items()),
        args.count,
        args.size,
        args.layers,
        args.methods or SPHERE_METHODS,
        a.Progress("sphere"),
    )
    print("\n".join(sphere_table(rows, args.count, args.size, gl)))
    if args.json is not None:
        _write_rows(args.json, gl, rows)
    return 0


def _gpu(args: argparse.Namespace) -> int:
    from relief_core.tools.bench import bench_gpu, gpu_table

    _json_folder(args)
    rows, gl = bench_gpu(args.runs)
    print("\n".join(gpu_table(rows, args.runs, gl)))
    if args.json is not None:
        _write_rows(args.json, gl, rows)
    return 0


def _triangles(args: argparse.Namespace) -> int:
    import tempfile

    from relief_core.tools.triangles import bench_triangles, triangles_table

    _json_folder(args)
    with tempfile.TemporaryDirectory() as tmp:
        rows, gl = bench_triangles(Path(tmp), args.counts, args.size, args.runs, a.Progress())
    print("\n".join(triangles_table(rows, args.size, gl)))
    if args.json is not None:
        _write_rows(args.json, gl, rows, size=list(args.size))
    return 0


def _write_rows(path: Path, gl: str, rows: list[Any], **extra: Any) -> None:
    """A sub-bench's --json: the GL renderer, ``extra`` and each row's figures."""
    a.write_json(path, {"gl_renderer": gl, **extra, "rows": [r.as_json() for r in rows]})


def _crowd(args: argparse.Namespace) -> int:
    from relief_core.tools.crowd_bench import bench_crowd, crowd_table, slope

    _json_folder(args)
    rows, gl = bench_crowd(args.counts, args.size, args.frames, progress=a.Progress("crowds"))
    print("\n".join(crowd_table(rows, args.size, gl)))
    for choice in ("offset", "offset --lod", "offset reuse"):
        print(f"  {choice}: CPU side grows as N^{slope(rows, choice):.2f} (1: with N, 0: not)")
    if args.plot is not None:
        from relief_core.tools.plots import crowd_cost

        crowd_cost(rows, args.plot, gl)
    if args.json is not None:
        _write_rows(args.json, gl, rows, size=list(args.size))
    return 0


def _lod(args: argparse.Namespace) -> int:
    from relief_core.tools.lod_bench import bench_lod, lod_table

    _json_folder(args)
    rows, gl = bench_lod(args.runs, args.size, progress=a.Progress("views"))
    print("\n".join(lod_table(rows, args.size, gl)))
    if args.json is not None:
        _write_rows(args.json, gl, rows, size=list(args.size))
    return 0


def _reuse(args: argparse.Namespace) -> int:
    from relief_core.tools.reuse_bench import bench_reuse, reuse_table

    _json_folder(args)
    rows, gl = bench_reuse(args.frames, args.size, progress=a.Progress("orbits"))
    print("\n".join(reuse_table(rows, args.frames, args.size, gl)))
    if args.json is not None:
        _write_rows(args.json, gl, rows, size=list(args.size), frames=args.frames)
    return 0


def _table1(args: argparse.Namespace) -> int:
    from relief_core.scene_file import load_scene
    from relief_core.tools.bench import bench_table1, table1_lines, table1_ratios

    _json_folder(args)
    scene = args.scene or paths.SCENES["courtyard"]
    load_scene(scene)  # bad input: one line before any GL work
    rows, gl = bench_table1(scene, args.runs, args.size, a.Progress("rounds"))
    w, h = args.size
    header = f"Table 1 ({scene}, {w}x{h}, median of {args.runs} rounds, {gl}):"
    print("\n".join(table1_lines(rows, header)))
    if args.json is not None:
        a.write_json(
            args.json,
            {
                "scene": str(scene),
                "size": [w, h],
                "gl_renderer": gl,
                "table1": [r.as_json() for r in rows],
                "ratios": table1_ratios(rows),
            },
        )
    return 0


def _suite(args: argparse.Namespace) -> int:
    """`relief bench`: pre-warp, Table 1, the sweep, the flicker; JSON, CSV and plots."""
    from relief_core.tools.bench import bench_prewarp, bench_table1
    from relief_core.tools.sweep import (
        COURTYARD,
        flicker_table,
        plan,
        run_flicker,
        run_sweep,
        sweep_table,
        write_csv,
    )

    for path, option in ((args.suite_json, "--json"), (args.csv, "--csv")):
        if path is not None:
            a.folder_of(path, option)
    if args.plots is not None and not args.plots.is_dir():
        raise InputError(f"--plots {args.plots}", "is not a folder")
    quick = args.quick
    pre = bench_prewarp(256, 20 if quick else 100)
    print(
        f"pre-warp of one 256² face: {pre.ms:.3f} ms median (plain copy {pre.copy_ms:.3f} ms, "
        f"ratio {pre.ratio:.1f})"
    )
    t1, _ = bench_table1(COURTYARD, 5 if quick else 30, (256, 256) if quick else (512, 512))
    for r in t1:
        print(f"Table 1: {r.mode:<18} {r.method:<9} {r.fps:7.1f} fps ({r.ms:.2f} ms)")
    sweep_plan = plan(quick)
    rows, machine = run_sweep(sweep_plan, a.Progress("sweep"))
    flicker = run_flicker(6 if quick else 24)
    print("\n".join(sweep_table(rows, sweep_plan.views, machine)))
    print("\n".join(flicker_table(flicker)))
    if args.suite_json is not None:
        a.write_json(
            args.suite_json,
            {
                "machine": machine,
                "table1": [r.as_json() for r in t1],
                "prewarp": {k: pre.as_json()[k] for k in ("size", "ms", "copy_ms", "ratio")},
                "sweep": [r.as_json() for r in rows],
                "flicker": [r.as_json() for r in flicker],
            },
        )
    if args.csv is not None:
        write_csv(args.csv, rows)
    if args.plots is not None:
        from relief_core.tools import plots

        who = f"{machine['cpu']}, {machine['gl_renderer']}"
        plots.time_against_error(rows, args.plots / "time-vs-error.png", who)
        plots.time_against_size(rows, args.plots / "time-vs-size.png", who)
        print(f"plots: {args.plots / 'time-vs-error.png'}, {args.plots / 'time-vs-size.png'}")
    return 0
