"""A picture of `meniscus view` as a browser shows it: the README's docs/images/viewer.png, and the
test that the page draws (tests/test_view.py).

    python -m tools.viewer_screenshot RUN_DIR OUT.png [--frame N] [--colour speed|density|plain]

Drives a Chromium that is already installed (Debian's `chromium`, or one that Playwright installed)
with Playwright, headless and with WebGL in software (SwiftShader), so no display or GPU is needed.
"""

from __future__ import annotations

import argparse
import shutil
import time
from contextlib import contextmanager
from pathlib import Path

# headless as root, software WebGL; no background connections (there is no network to make them to)
CHROMIUM_ARGS = ["--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--no-first-run"]


def chromium() -> str | None:
    """The Chromium to drive: one on PATH, else None (Playwright then uses its own, if it has one)."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if path := shutil.which(name):
            return path
    return None


def has_browser() -> bool:
    """Whether Playwright is installed and has a Chromium to start (one on PATH, or its own)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return False
    if chromium() is not None:
        return True
    with sync_playwright() as p:
        return Path(p.chromium.executable_path).is_file()


@contextmanager
def page(url: str, size: tuple[int, int] = (1280, 800)):
    """A headless Chromium tab on `url`."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium(), args=CHROMIUM_ARGS)
        try:
            tab = browser.new_page(viewport={"width": size[0], "height": size[1]})
            tab.goto(url)
            yield tab
        finally:
            browser.close()


def wait_drawn(viewer, tab, timeout: float = 60.0) -> None:  # noqa: ANN001
    """Wait until the viewer has sent a frame to this tab and the tab shows its caption."""
    end = time.monotonic() + timeout
    while viewer.shown is None:
        if time.monotonic() > end:
            raise TimeoutError("the viewer sent no frame to the browser")
        time.sleep(0.1)
    tab.get_by_text(f"frame {viewer.shown} of").wait_for(timeout=timeout * 1e3)


def capture(tab, path: Path, tries: int = 20) -> None:  # noqa: ANN001
    """A PNG of the tab once two captures in a row agree (new points fade in over a few seconds
    when WebGL runs in software). Through the DevTools protocol: Playwright's own screenshot waits
    for the page to settle in ways that take a quarter of a minute with a WebGL canvas."""
    import base64

    session = tab.context.new_cdp_session(tab)
    previous = None
    for _ in range(tries):
        tab.wait_for_timeout(700)
        png = base64.b64decode(session.send("Page.captureScreenshot", {"format": "png"})["data"])
        if png == previous:
            break
        previous = png
    Path(path).write_bytes(png)


def dismiss_notices(tab) -> None:  # noqa: ANN001
    """Close the page's notices (e.g. that WebGL runs in software), which would cover the scene."""
    for button in tab.locator(".mantine-Notification-root button").all():
        button.click(timeout=5000)
    tab.wait_for_timeout(500)


def screenshot(run_dir: Path, out: Path, frame: int | None = None, colour: str = "speed",
               size: tuple[int, int] = (1280, 800)) -> None:
    from meniscus.view import Viewer

    viewer = Viewer(port=0)
    try:
        viewer.show(run_dir)
        with page(viewer.url, size) as tab:
            wait_drawn(viewer, tab)
            viewer.set_colour(colour)
            if frame is not None:
                viewer.set_frame(frame)
            wait_drawn(viewer, tab)
            dismiss_notices(tab)
            capture(tab, out)
    finally:
        viewer.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--frame", type=int, default=None, help="frame to show (default: the newest)")
    parser.add_argument("--colour", default="speed", choices=("speed", "density", "plain"))
    args = parser.parse_args()
    screenshot(args.run_dir, args.out, args.frame, args.colour)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
