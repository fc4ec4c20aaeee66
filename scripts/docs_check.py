"""Open the built docs site in headless Chromium: ``make docs-check`` (after ``make docs``).

    python scripts/docs_check.py site --out build/docs-check

Serves the site on a free local port and drives Debian's Chromium over the DevTools protocol (on
a pipe, so nothing beyond the standard library). For the home page and one env page it waits for
every ``<img>`` to finish, requires each to have decoded (a natural width > 0) after a 200 (or a
304) from the server, and screenshots the whole page. Then it opens the home page with
``?q=curriculum``, which Material's search reads, waits for the search worker to list results
and screenshots that.
Writes ``home.png``, ``env.png`` and ``search.png`` to ``--out``; exits 1 naming what failed.
"""

from __future__ import annotations

import argparse
import base64
import functools
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any
from urllib.parse import urljoin, urlsplit

PAGES = {"home": "", "env": "envs/dmc/"}
QUERY = "curriculum"
WIDTH, HEIGHT = 1280, 1600
FULL_HEIGHT = 12000  # px: a whole page down to its images, within a PNG a viewer opens
TIMEOUT = 60.0  # s, for a page to load, its images to finish and the search to answer
IMAGES = "Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, i.naturalWidth])"
RESULTS = (
    "[document.querySelectorAll('.md-search-result__item').length,"
    " (document.querySelector('.md-search-result__meta') || {}).textContent || '']"
)


class Server(ThreadingHTTPServer):
    """A static server of one folder that records the status of each path it was asked for."""

    def __init__(self, root: Path) -> None:
        self.status: dict[str, int] = {}
        super().__init__(("127.0.0.1", 0), functools.partial(_Handler, directory=str(root)))


class _Handler(SimpleHTTPRequestHandler):
    server: Server

    def send_response(self, code: int, message: str | None = None) -> None:
        self.server.status[urlsplit(self.path).path] = int(code)
        super().send_response(code, message)

    def log_message(self, format: str, *args: object) -> None:
        pass


class Browser:
    """Headless Chromium driven over ``--remote-debugging-pipe`` (fd 3 in, fd 4 out, JSON
    messages ended by NUL), attached to one page."""

    def __init__(self) -> None:
        binary = shutil.which("chromium") or shutil.which("chromium-browser")
        if binary is None:
            sys.exit(
                "chromium is not installed: apt-get install -y chromium (make docs-check does)"
            )
        to_child, self._write = os.pipe()
        self._read, from_child = os.pipe()

        def pipes() -> None:  # in the child: its fds 3 and 4 are the protocol's pipe
            os.dup2(to_child, 3)
            os.dup2(from_child, 4)

        self._profile = tempfile.TemporaryDirectory()
        self._proc = subprocess.Popen(
            [binary, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
             "--remote-debugging-pipe", f"--window-size={WIDTH},{HEIGHT}",
             f"--user-data-dir={self._profile.name}", "about:blank"],
            preexec_fn=pipes, close_fds=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        os.close(to_child)
        os.close(from_child)
        self._buffer, self._id, self.session = b"", 0, None
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.call("Target.attachToTarget", targetId=target, flatten=True)[
            "sessionId"
        ]
        self.call("Page.enable")

    def _message(self) -> dict[str, Any]:
        while b"\0" not in self._buffer:
            chunk = os.read(self._read, 1 << 16)
            if not chunk:
                raise RuntimeError("chromium closed the DevTools pipe")
            self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        """Send one command and return its result (events that arrive meanwhile are dropped)."""
        self._id += 1
        message = {"id": self._id, "method": method, "params": params}
        if self.session:
            message["sessionId"] = self.session
        os.write(self._write, json.dumps(message).encode() + b"\0")
        while True:
            reply = self._message()
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]

    def evaluate(self, expression: str) -> Any:
        return self.call("Runtime.evaluate", expression=expression, returnByValue=True)["result"][
            "value"
        ]

    def open(self, url: str) -> None:
        """Navigate and wait until the document has loaded."""
        self.call("Page.navigate", url=url)
        self.wait("document.readyState === 'complete' && location.href === " + json.dumps(url))

    def wait(self, condition: str) -> bool:
        """Poll a JavaScript condition until it holds or TIMEOUT passes."""
        end = time.monotonic() + TIMEOUT
        while time.monotonic() < end:
            if self.evaluate(condition):
                return True
            time.sleep(0.2)
        return False

    def screenshot(self, path: Path, whole: bool = True) -> None:
        """The viewport, or ``whole``: the page from its top, at most FULL_HEIGHT pixels."""
        height = min(self.evaluate("document.documentElement.scrollHeight"), FULL_HEIGHT)
        clip = {"x": 0, "y": 0, "width": WIDTH, "height": height, "scale": 1}
        shot = {"captureBeyondViewport": True, "clip": clip} if whole else {}
        data = self.call("Page.captureScreenshot", format="png", **shot)["data"]
        path.write_bytes(base64.b64decode(data))

    def close(self) -> None:
        self._proc.kill()
        self._proc.wait()
        os.close(self._read)
        os.close(self._write)
        self._profile.cleanup()


def check_page(browser: Browser, server: Server, url: str, shot: Path) -> list[str]:
    """Load ``url``, wait for its images, screenshot it; the problems (none: an empty list)."""
    browser.open(url)
    browser.wait("Array.from(document.images).every(i => i.complete)")
    images = browser.evaluate(IMAGES)
    browser.screenshot(shot)
    problems = [] if images else [f"{url}: no images"]
    for src, complete, width in images:
        code = server.status.get(urlsplit(urljoin(url, src)).path)
        if code not in (200, 304) or not complete or width == 0:  # 304: cached by an earlier page
            problems.append(f"{url}: image {src}: HTTP {code}, complete {complete}, width {width}")
    print(f"{url}: {len(images)} images, {len(images) - len(problems)} loaded -> {shot}")
    return problems


def check_search(browser: Browser, server: Server, base: str, shot: Path) -> list[str]:
    """Search from the home page; the problems (none: an empty list)."""
    url = urljoin(base, f"?q={QUERY}")
    browser.open(url)
    browser.wait(RESULTS + "[0] > 0")
    count, meta = browser.evaluate(RESULTS)
    browser.screenshot(shot, whole=False)
    index = server.status.get("/search/search_index.json")
    print(f"{url}: search index HTTP {index}, {count} results shown ({meta.strip()!r}) -> {shot}")
    return [] if count else [f"{url}: no search results for {QUERY!r} (index: HTTP {index})"]


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("site", type=Path, help="the built site (make docs: site/)")
    p.add_argument("--out", type=Path, default=Path("build/docs-check"))
    args = p.parse_args(argv)
    if not (args.site / "index.html").is_file():
        sys.exit(f"{args.site}/index.html not found: run make docs first")
    args.out.mkdir(parents=True, exist_ok=True)
    server = Server(args.site.resolve())
    threading.Thread(target=server.serve_forever, daemon=True).start()
    base = f"http://127.0.0.1:{server.server_address[1]}/"
    browser = Browser()
    try:
        problems = [
            line
            for name, page in PAGES.items()
            for line in check_page(browser, server, urljoin(base, page), args.out / f"{name}.png")
        ]
        problems += check_search(browser, server, base, args.out / "search.png")
    finally:
        browser.close()
        server.shutdown()
    for line in problems:
        print(f"FAIL {line}", file=sys.stderr)
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
