"""``relief bench`` without a sub-benchmark: the whole suite."""

from __future__ import annotations

import argparse

from relief_core.errors import InputError
from viewer.cli import outputs


def run(args: argparse.Namespace) -> int:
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
            outputs.folder_of(path, option)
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
    rows, machine = run_sweep(sweep_plan, outputs.Progress("sweep"))
    flicker = run_flicker(6 if quick else 24)
    print("\n".join(sweep_table(rows, sweep_plan.views, machine)))
    print("\n".join(flicker_table(flicker)))
    if args.suite_json is not None:
        outputs.write_json(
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
