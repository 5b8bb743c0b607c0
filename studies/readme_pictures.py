"""The README's pictures, made by the project's own commands: ``python -m firmopt.studies.readme_pictures``.

1. ``firmopt synthesize`` (Allegro, the built-in cylinder, adverse prior, seed 0) writes a grasp
   record and its picture (``render_grasp``: the hand's visual meshes, the translucent object, the
   contact arrows) -> ``grasp.png``;
2. ``firmopt view`` writes that grasp's interactive page; headless Chromium
   (:mod:`firmopt.viewer.browser`) takes its screenshot -> ``view.png`` (the scene with the
   friction cones at mu_nom and v_beta, the certificate, eps(mu) with the prior's density).

The interactive page itself (several MB, plotly.js inside) is written to a temporary folder, not
kept. Default output folder: ``studies/readme`` beside this file.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    from firmopt.cli import main as firmopt
    from firmopt.viewer.browser import screenshot

    parser = argparse.ArgumentParser(prog="python -m firmopt.studies.readme_pictures", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "readme")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        pool = Path(tmp) / "grasp.jsonl"
        rc = firmopt(["synthesize", "--hand", "allegro", "--object", "cylinder", "--prior", "adverse", "--seed", "0",
                      "--out", str(pool), "--render", "--quiet"])
        if rc:
            return rc
        (picture,) = Path(tmp).glob("grasp_*.png")  # synthesize --render: <pool stem>_<seed>.png
        shutil.copyfile(picture, args.out / "grasp.png")
        page = Path(tmp) / "grasp.html"
        rc = firmopt(["view", str(pool), "--prior", "adverse", "--out", str(page)])
        if rc:
            return rc
        screenshot(page, args.out / "view.png", width=1400, height=850)
    print(f"wrote {args.out / 'grasp.png'} and {args.out / 'view.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
