"""A headless Chromium as the viewer's renderer, for ``hhm view --screenshot`` and the tests.

viser draws in the browser (three.js), so an image of the scene needs a browser: this starts
Debian's ``chromium`` without a window, with WebGL in software (SwiftShader, so no GPU or
display is needed), lets it connect to the viewer, and asks that client for a render of its
canvas (viser's ``get_render``). The browser is always stopped and its profile folder removed,
on success, error or signal.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from hhm_cli.errors import ViewerError

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
CONNECT_TIMEOUT_S = 60.0
SETTLE_S = 1.5
"""After the client connects: time for it to receive the scene and compile its shaders
(SwiftShader is slow at the first frame) before the first render is asked for."""
POLL_S = 0.5
"""Between renders while the picture is still changing."""
BLANK_WAIT_S = 10.0
"""An empty picture is taken as the answer only after it stays empty this long (every layer
hidden); before, it is a scene still arriving: on a loaded machine 1.5 s was not enough."""


def find_browser() -> str:
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    raise ViewerError(
        "a screenshot needs a headless Chromium and none is on PATH (looked for "
        f"{', '.join(BROWSERS)}; on Debian: apt-get install chromium)"
    )


def browser_command(binary: str, url: str, width: int, height: int, profile: str) -> list[str]:
    return [
        binary,
        "--headless=new",
        "--no-sandbox",  # root in containers and CI
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--no-first-run",
        "--disable-extensions",
        f"--user-data-dir={profile}",
        f"--window-size={width},{height}",
        url,
    ]


class HeadlessBrowser:
    """``with HeadlessBrowser(url, w, h):`` a browser tab on ``url`` for the block's length."""

    def __init__(self, url: str, width: int = 1280, height: int = 720) -> None:
        self.binary = find_browser()
        self.url, self.width, self.height = url, width, height
        self._proc: subprocess.Popen | None = None
        self._profile: str | None = None

    def __enter__(self) -> HeadlessBrowser:
        self._profile = tempfile.mkdtemp(prefix="hhm-view-browser-")
        cmd = browser_command(self.binary, self.url, self.width, self.height, self._profile)
        self._proc = subprocess.Popen(
            cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        return self

    def __exit__(self, *exc) -> None:
        if self._proc is not None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        if self._profile is not None:
            shutil.rmtree(self._profile, ignore_errors=True)

    def alive(self) -> bool:
        return self._proc is not None and self._proc.poll() is None


def render(server, width: int, height: int, timeout_s: float = CONNECT_TIMEOUT_S) -> np.ndarray:
    """(height, width, 4) uint8 RGBA of the scene as a headless browser draws it: rendered
    until two renders in a row agree (and, if empty, stay so for :data:`BLANK_WAIT_S`)."""
    with HeadlessBrowser(f"http://{server.get_host()}:{server.get_port()}", width, height) as b:
        deadline = time.monotonic() + timeout_s
        while not server.get_clients():
            if not b.alive():
                raise ViewerError(f"{b.binary} exited before it connected to the viewer")
            if time.monotonic() > deadline:
                raise ViewerError(f"{b.binary} did not connect to the viewer in {timeout_s:g} s")
            time.sleep(0.1)
        time.sleep(SETTLE_S)
        client = next(iter(server.get_clients().values()))
        deadline = time.monotonic() + timeout_s
        previous, blank_since = None, None
        while True:
            try:
                image = np.asarray(
                    client.get_render(height, width, transport_format="png", timeout=timeout_s)
                )
            except TimeoutError:
                raise ViewerError(f"the browser did not render within {timeout_s:g} s") from None
            now = time.monotonic()
            drawn = bool(image[..., 3].any()) if image.shape[-1] == 4 else True
            if not drawn and blank_since is None:
                blank_since = now
            settled = previous is not None and np.array_equal(image, previous)
            if settled and (drawn or now - blank_since >= BLANK_WAIT_S):
                return image
            if now > deadline:
                raise ViewerError(f"the browser's picture did not settle within {timeout_s:g} s")
            previous = image
            time.sleep(POLL_S)


def write_png(image: np.ndarray, path: str | Path) -> Path:
    """An RGBA image as a PNG, written atomically, over an opaque white background (a
    transparent canvas would look blank in most image viewers)."""
    import imageio.v3 as iio

    from hhm_cli.atomic import atomic_path

    img = np.asarray(image, dtype=float)
    if img.shape[-1] == 4:
        alpha = img[..., 3:4] / 255.0
        img = img[..., :3] * alpha + 255.0 * (1.0 - alpha)
    out = np.clip(np.round(img), 0, 255).astype(np.uint8)
    path = Path(path)
    with atomic_path(path) as tmp:
        iio.imwrite(tmp, out, extension=".png")
    return path
