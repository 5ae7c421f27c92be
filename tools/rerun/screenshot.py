"""Screenshot of a hawk recording in the Rerun viewer, at one moment of the run.

    python3 screenshot.py RUN.rrd OUT.png [SIM_TIME_S] [WIDTHxHEIGHT]

Spawns the viewer that ships in the rerun-sdk wheel (headless: it needs a Vulkan adapter, which
Mesa's lavapipe gives without a GPU — Debian's mesa-vulkan-drivers), opens the recording, pauses
the `sim_time` timeline at SIM_TIME_S (default 45) and saves the whole viewer as a PNG. This is
how the README's screenshot of paper-4.1 was made.
"""

import shutil
import sys
import time
from pathlib import Path

import rerun as rr


def main(rrd, png, at=45.0, size="1600x1000"):
    # The viewer beside this interpreter (a venv's bin/), else on PATH.
    beside = Path(sys.executable).with_name("rerun")
    exe = str(beside) if beside.exists() else shutil.which("rerun")
    viewer = rr.Viewer.spawn(headless=True, hide_welcome_screen=True, port=9877,
                             executable_path=exe, extra_args=["--window-size", size])
    try:
        viewer.open(str(Path(rrd).resolve()))
        time.sleep(5)  # let it load the file
        viewer.set_time("sim_time", duration=at, play_state="paused")
        time.sleep(2)
        viewer.save_screenshot(str(Path(png).resolve()))
    finally:
        viewer.quit()


if __name__ == "__main__":
    if len(sys.argv) < 3:
        print(__doc__, file=sys.stderr)
        sys.exit(64)
    main(sys.argv[1], sys.argv[2], *([float(sys.argv[3])] if len(sys.argv) > 3 else []),
         *(sys.argv[4:5]))
