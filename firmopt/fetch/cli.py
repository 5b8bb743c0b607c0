"""``firmopt data fetch ycb [NAMES...] [--dir DIR]``: download the paper's YCB scans.

The scans come from the YCB object set's own distribution (Google 16k scans), are checked against
the sha256 pinned in firmopt's table, unpacked in the official layout into the default data folder
(``firmopt.objects.default_ycb_dir()``: ``$FIRMOPT_YCB_DIR``, else ``$FIRMOPT_DATA_DIR/ycb``, else
``~/.local/share/firmopt/ycb``), and remeshed watertight where the scan is open. An interrupted
download resumes where it stopped when the command is run again.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    fetch = sub.add_parser("fetch", help="download a data set the paper uses")
    what = fetch.add_subparsers(dest="dataset", required=True, metavar="DATASET")
    ycb = what.add_parser("ycb", help="the YCB scans of the paper's objects (Google 16k)",
                          description="Download the YCB scans of the paper's objects.")
    ycb.add_argument("names", nargs="*", metavar="NAME",
                     help="objects (006_mustard_bottle, mustard_bottle or 006); default: all five of the paper")
    ycb.add_argument("--dir", type=Path, default=None,
                     help="target folder (default: firmopt.objects.default_ycb_dir(), where fo.objects.ycb looks)")
    ycb.add_argument("--sources", type=Path, default=None,
                     help="a download table of your own (JSON: base_url, objects {name: {file, sha256}})")
    ycb.add_argument("--base-url", default=None, help="another base address for the archives (a mirror)")
    ycb.add_argument("--force", action="store_true", help="fetch again objects already present")
    ycb.add_argument("--quiet", action="store_true", help="no progress bars")


def run(args: argparse.Namespace) -> int:
    from . import ChecksumError, fetch_ycb

    try:
        done = fetch_ycb(args.names or None, args.dir, sources=args.sources, base_url=args.base_url,
                         force=args.force, progress=not args.quiet, log=print)
    except ChecksumError as exc:
        print(f"firmopt data fetch ycb: checksum mismatch: {exc}", file=sys.stderr)
        return 1
    if done:
        print(f"{len(done)} YCB objects in {Path(done[0].folder).parent}; load one with fo.objects.ycb({done[0].name!r})")
    return 0
