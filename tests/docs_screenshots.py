"""Refresh the manual's pictures: the browser tests' screenshots and the benchmark's summary figure.

The headless-Chromium tests write their screenshots into ``test-artifacts/`` (console.png from
``test_browser.py``, slow_plots_only.png from ``test_slow_browser.py``, ...). This copies the
ones the manual shows into ``docs/assets/``, quantised to 256 colours (the UI's flat colours
survive; a 1600 x 1000 shot drops from ~250 kB to ~100 kB), and the benchmark's committed
``sim/bench/summary.png`` byte for byte (``tests/test_readme.py`` checks the copy)::

    python -m tests.docs_screenshots          # copy what test-artifacts/ holds now
    python -m tests.docs_screenshots --run    # run the browser tests that take them first (~5 min)
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "test-artifacts"
ASSETS = ROOT / "docs" / "assets"

#: screenshot in test-artifacts/ -> the test that takes it
SHOTS = {
    "console.png": "tests/server/test_browser.py::test_console_in_a_real_browser",
    "console_ab.png": "tests/server/test_browser.py::test_console_in_a_real_browser",
    "sweep_map.png": "tests/server/test_browser.py::test_console_in_a_real_browser",
    "slow_plots_only.png": "tests/server/test_slow_browser.py",
    "token_mode.png": "tests/server/test_neighbours.py",
}
#: committed figures shown as they are: source -> path under docs/assets/
FIGURES = {
    ROOT / "sim" / "bench" / "summary.png": "bench/summary.png",
    ROOT / "sim" / "bench" / "hte" / "hte_grasp_grasp_centre.png": "bench/hte_grasp_grasp_centre.png",
}


def shrink(src: Path, dst: Path) -> None:
    """``src`` as a 256-colour PNG at ``dst`` (no dithering: text and lines stay sharp)."""
    with Image.open(src) as im:
        im.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(
            dst, "PNG", optimize=True
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", action="store_true", help="run the browser tests that take the screenshots first")
    args = ap.parse_args(argv)
    if args.run:
        tests = sorted(set(SHOTS.values()))
        rc = subprocess.call([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *tests], cwd=ROOT)
        if rc:
            print(f"the browser tests failed (exit {rc}); nothing copied", file=sys.stderr)
            return rc
    missing = [name for name in SHOTS if not (ARTIFACTS / name).is_file()]
    if missing:
        print(
            f"not in {ARTIFACTS}: {', '.join(missing)} (run with --run, or run: {' '.join(SHOTS[m] for m in missing)})",
            file=sys.stderr,
        )
        return 1
    ASSETS.mkdir(parents=True, exist_ok=True)
    for name in SHOTS:
        shrink(ARTIFACTS / name, ASSETS / name)
        print(f"docs/assets/{name}: {(ASSETS / name).stat().st_size // 1024} kB")
    for src, rel in FIGURES.items():
        (ASSETS / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, ASSETS / rel)
        print(f"docs/assets/{rel}: copied from {src.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
