"""``relief screenshots``: the screenshot regression suite (check, or --update the
references), and the README's pictures (--pictures)."""

from __future__ import annotations

import argparse
import os
from typing import Any

from viewer.cli import outputs


def add_parser(sub: Any) -> None:
    ss = sub.add_parser(
        "screenshots",
        help="check (or --update) the screenshot regression references",
        description="Render every bundled scene x mode x method from the named views "
        "(front, oblique, grazing, closeup) headless and compare each with its reference in "
        "screenshots/reference/ (OpenImageIO compare: fail when over 0.1 % of pixels differ "
        "by more than 2/255 or any pixel by more than 0.1; looser — 3 % over 8/255, none over "
        "0.5 — when the GL renderer is not the one the references were made with). Failures "
        "are written as result | reference | difference x8 into test-artifacts/screenshots/.",
    )
    ss.add_argument(
        "--update", action="store_true", help="rewrite the references and list what changed"
    )
    ss.add_argument(
        "--pictures",
        action="store_true",
        help="remake the README's pictures of the bundled scenes in screenshots/ instead",
    )
    ss.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # The references are llvmpipe's (bit-identical across runs and thread counts);
    # softpipe silently changes pixels.
    os.environ.setdefault("GALLIUM_DRIVER", "llvmpipe")
    from relief_core.tools import paths
    from relief_core.tools import screenshots as shots

    if args.pictures:
        from relief_core.tools.pictures import make_all

        for path in make_all(outputs.Progress("pictures")):
            print(f"wrote {path}")
        return 0
    if args.update:
        changed, total = shots.update(outputs.Progress("screenshots"))
        print(f"{len(changed)} of {total} references changed in {paths.REFERENCE_DIR}")
        for name in changed:
            print(f"  {name}")
        return 0
    failures, tol, total = shots.check(outputs.Progress("screenshots"))
    which = "strict" if tol == shots.STRICT else "loose (another GL renderer)"
    print(f"{total - len(failures)} of {total} screenshots match ({which} tolerance)")
    for name, why in failures:
        print(f"  {name}: {why}")
    if failures:
        print(f"pictures of the failures: {paths.FAILURE_DIR}")
    return 1 if failures else 0
