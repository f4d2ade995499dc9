"""Screenshot of an ``.rrd`` in the real rerun viewer (the one of the pinned rerun-sdk) on a virtual display.

Not part of CI: it needs Debian's ``xvfb``, ``mesa-vulkan-drivers`` (lavapipe, a CPU Vulkan driver) and
``xdotool``::

    apt-get install xvfb mesa-vulkan-drivers xdotool
    .venv/bin/python scripts/rrd_screenshot.py data/rollouts/heuristic.rrd reports/figures/rerun_rollout.png

Starts ``Xvfb`` with the Composite extension disabled (``-extension Composite``: with it, a capture of
the screen is black), a little larger than the viewer's window, and moves the pointer off the window
(else the viewer shows a hover tooltip). Runs the viewer of the pinned rerun-sdk on the recording with
``WGPU_BACKEND=vulkan`` and the lavapipe ICD; it opens the recording's saved blueprint. Two ways to take
the picture:

- default: ``rerun FILE --window-size WxH --screenshot-to PNG``: the viewer writes the PNG itself once
  the recording is loaded (the time cursor near the start), at twice the window size; it is scaled to
  the window size (``--hidpi`` keeps it).
- ``--after S``: the viewer plays the recording and the screen is captured ``S`` seconds after its start
  (loading takes 20-40 s on this machine), mid-episode.

The viewer's analytics are disabled and its state kept in a throwaway directory (``XDG_*``), so
nothing of the user's rerun configuration is read or changed. The display is stopped at the end.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from PIL import Image

LAVAPIPE_ICD = Path("/usr/share/vulkan/icd.d/lvp_icd.x86_64.json")
DISPLAY_WAIT_S = 10.0
"""Time Xvfb gets to open its socket."""


def _free_display() -> int:
    """A display number without an X lock file."""
    for n in range(90, 200):
        if not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists():
            return n
    raise SystemExit("error: no free X display number in 90..199")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


SCREEN_MARGIN_PX = 64
"""The virtual screen is this much larger than the window; the pointer waits in the margin."""


def _start_display(n: int, width: int, height: int) -> subprocess.Popen:
    screen = f"{width + SCREEN_MARGIN_PX}x{height + SCREEN_MARGIN_PX}x24"
    xvfb = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", screen, "-extension", "Composite",
                             "-nolisten", "tcp"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + DISPLAY_WAIT_S
    while not Path(f"/tmp/.X11-unix/X{n}").exists():
        if xvfb.poll() is not None or time.monotonic() > deadline:
            xvfb.kill()
            raise SystemExit(f"error: Xvfb :{n} did not start: {xvfb.stderr.read().decode()[-500:]}")
        time.sleep(0.1)
    return xvfb


def _park_pointer(env: dict[str, str], width: int, height: int) -> None:
    """Move the pointer into the screen's margin, off the viewer's window."""
    x, y = width + SCREEN_MARGIN_PX // 2, height + SCREEN_MARGIN_PX // 2
    try:
        subprocess.run(["xdotool", "mousemove", str(x), str(y)], env=env, check=True, capture_output=True)
    except (OSError, subprocess.CalledProcessError):
        print("warning: xdotool failed; the screenshot may show a hover tooltip", file=sys.stderr)


def screenshot(rrd: Path, out: Path, *, size: str = "1600x1000", timeout_s: float = 300.0,
               hidpi: bool = False, after_s: float | None = None, blueprint: Path | None = None) -> float:
    """Render ``rrd`` in the rerun viewer and write ``out`` (PNG); returns the seconds it took.

    :param after_s: capture the screen this long after the viewer started (it plays meanwhile);
        None: the viewer's own screenshot once the recording is loaded.
    :param blueprint: an ``.rbl`` to open with the recording (e.g. another tab active) instead of its own.
    """
    if not rrd.is_file():
        raise SystemExit(f"error: {rrd}: file not found")
    if not LAVAPIPE_ICD.is_file():
        raise SystemExit(f"error: {LAVAPIPE_ICD} missing: apt-get install mesa-vulkan-drivers")
    rerun = Path(sys.executable).with_name("rerun")
    out.parent.mkdir(parents=True, exist_ok=True)
    width, height = (int(v) for v in size.split("x"))
    start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="rrd_screenshot_") as home:
        runtime = Path(home, "runtime")
        runtime.mkdir(mode=0o700)
        n = _free_display()
        env = {**os.environ, "DISPLAY": f":{n}", "WGPU_BACKEND": "vulkan", "VK_ICD_FILENAMES": str(LAVAPIPE_ICD),
               "XDG_CONFIG_HOME": f"{home}/config", "XDG_DATA_HOME": f"{home}/data",
               "XDG_CACHE_HOME": f"{home}/cache", "XDG_RUNTIME_DIR": str(runtime)}
        subprocess.run([str(rerun), "analytics", "disable"], env=env, check=True, capture_output=True)
        xvfb = _start_display(n, width, height)
        try:
            _park_pointer(env, width, height)
            extra = [str(blueprint)] if blueprint else []
            viewer = [str(rerun), str(rrd), *extra, "--window-size", size, "--hide-welcome-screen",
                      "--bind", "127.0.0.1", "--port", str(_free_port())]
            if after_s is None:
                image = _viewer_screenshot(viewer, Path(home, "shot.png"), env, timeout_s)
                if not hidpi and image.size != (width, height):
                    image = image.resize((width, height), Image.Resampling.LANCZOS)
            else:
                image = _screen_capture(viewer, f":{n}", env, after_s).crop((0, 0, width, height))
            image.save(out, optimize=True)
        finally:
            xvfb.terminate()
            xvfb.wait(timeout=10)
    return time.monotonic() - start


def _viewer_screenshot(viewer: list[str], png: Path, env: dict[str, str], timeout_s: float) -> Image.Image:
    result = subprocess.run([*viewer, "--screenshot-to", str(png)], env=env, capture_output=True, text=True,
                            timeout=timeout_s)
    if result.returncode != 0 or not png.is_file():
        raise SystemExit(f"error: rerun viewer failed ({result.returncode}):\n{result.stderr[-2000:]}")
    return Image.open(png).convert("RGB")


def _screen_capture(viewer: list[str], display: str, env: dict[str, str], after_s: float) -> Image.Image:
    from PIL import ImageGrab

    process = subprocess.Popen(viewer, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        time.sleep(after_s)
        if process.poll() is not None:
            raise SystemExit(f"error: rerun viewer exited ({process.returncode}):\n"
                             f"{process.stderr.read().decode()[-2000:]}")
        return ImageGrab.grab(xdisplay=display).convert("RGB")
    finally:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("rrd", type=Path, help="the recording")
    parser.add_argument("png", type=Path, help="the screenshot to write")
    parser.add_argument("--size", default="1600x1000", help="viewer window size in logical points (WxH)")
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds the viewer gets [s]")
    parser.add_argument("--hidpi", action="store_true", help="keep the viewer's 2x pixels")
    parser.add_argument("--after", type=float, metavar="S",
                        help="capture the screen S seconds after the viewer started, while it plays")
    parser.add_argument("--blueprint", type=Path, metavar="FILE.rbl",
                        help="open this blueprint with the recording (instead of the one saved in it)")
    args = parser.parse_args()
    seconds = screenshot(args.rrd, args.png, size=args.size, timeout_s=args.timeout, hidpi=args.hidpi,
                         after_s=args.after, blueprint=args.blueprint)
    print(f"{args.rrd} -> {args.png} ({seconds:.0f} s)")


if __name__ == "__main__":
    main()
