"""Screenshots of ``hydro view`` for the README, and the page's update rate in this browser.

    .venv/bin/python tools/view_screenshots.py [--out results/view] [--time 2.5]

Replays the bags ``make demo`` writes (results/demo/bag: hdhsm7; results/closed_loop/bag:
platform3) in headless Chromium, writes ``<out>/hdhsm7.png`` and ``<out>/platform3.png`` at the
given time, and prints the browser's frame rate while the bag plays (requestAnimationFrame, and how
often the page's time readout changed).
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from view_browser import ViewPage, chromium, free_port, install_hint, run_view, wait_url  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
BAGS = {"hdhsm7": "results/demo/bag", "platform3": "results/closed_loop/bag"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="results/view")
    ap.add_argument("--time", type=float, default=2.5, help="time of the screenshot, s")
    args = ap.parse_args(argv)
    if chromium() is None:
        print(install_hint(), file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for robot, bag in BAGS.items():
        bag = REPO / bag
        if not bag.exists():
            print(f"{bag} missing: run `make demo` first", file=sys.stderr)
            return 2
        log = Path(tempfile.mkstemp(suffix=".log")[1])
        proc, read = run_view([bag, "--port", free_port()], log_path=log)
        try:
            url = wait_url(read, 90)
            with ViewPage(url, width=1600, height=900) as page:
                page.set_time(args.time)
                page.page.mouse.move(5, 5)
                page.screenshot(out / f"{robot}.png")
                page.page.locator("xpath=//label[normalize-space(.)='play']").click()
                time.sleep(0.5)
                fps, updates = page.rates(4.0)
            print(f"{robot}: wrote {out / (robot + '.png')}; playing: browser {fps:.1f} frames/s, "
                  f"page updates {updates:.1f}/s")
        finally:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
            log.unlink(missing_ok=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
