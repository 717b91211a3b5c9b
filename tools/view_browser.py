"""Drive a ``hydro view`` page in headless Chromium (Playwright on Debian's /usr/bin/chromium).

Used by tests/test_view.py and tools/view_screenshots.py. Playwright's own browser download is
never used (it cannot run here): :func:`chromium` finds the system browser, and the flags keep it
off the network (it would otherwise try Google's hosts at every start) and render WebGL in
software (SwiftShader), as there is no GPU.
"""
from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import time

import numpy as np

FLAGS = ["--headless=new", "--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--no-first-run", "--disable-quic", "--disable-default-apps"]


def chromium() -> str | None:
    """Path of the system Chromium, or None."""
    for name in (os.environ.get("HYDRO_CHROMIUM"), "chromium", "chromium-browser", "/usr/bin/chromium"):
        if name and (path := shutil.which(name)):
            return path
    return None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_url(proc_log, timeout: float = 60.0) -> str:
    """The URL a ``hydro view`` process prints (``proc_log()`` returns its output so far)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = re.search(r"hydro view: (http://\S+)", proc_log())
        if m:
            return m.group(1)
        time.sleep(0.1)
    raise TimeoutError(f"hydro view printed no URL within {timeout} s:\n{proc_log()}")


class ViewPage:
    """One browser tab on a hydro view page."""

    def __init__(self, url: str, width: int = 1400, height: int = 900, timeout: float = 120.0):
        from playwright.sync_api import sync_playwright
        path = chromium()
        if path is None:
            raise RuntimeError("no Chromium: apt-get install chromium")
        self._pw = sync_playwright().start()
        self.browser = self._pw.chromium.launch(executable_path=path, args=FLAGS, headless=True)
        self.page = self.browser.new_page(viewport={"width": width, "height": height})
        self.external = []          # requests that left localhost (there must be none)
        self.page.on("request", self._request)
        self.page.goto(url, timeout=timeout * 1000)
        self.page.wait_for_selector("canvas", timeout=timeout * 1000)
        self.page.get_by_text("Connected", exact=True).wait_for(timeout=timeout * 1000)
        self.page.wait_for_function("() => document.body.innerText.includes('t = ')", timeout=timeout * 1000)
        self.dismiss_notifications()

    def _request(self, request) -> None:
        url = request.url
        if not url.startswith(("http://127.0.0.1", "ws://127.0.0.1", "http://localhost", "data:", "blob:")):
            self.external.append(url)

    def dismiss_notifications(self) -> None:
        """Hide the client's notices ('software WebGL rendering detected', posted again whenever it
        re-measures its frame rate): they would cover part of the scene in screenshots."""
        self.page.add_style_tag(content=".mantine-Notifications-root { display: none !important; }")
        self.frames()

    def frames(self, n: int = 3) -> None:
        """Wait until the browser has drawn n more frames (requestAnimationFrame): what the page has
        been given is then on the screen, however slowly this machine draws — not a fixed time."""
        self.page.evaluate("""(n) => new Promise(done => {
            let k = 0; const f = () => (++k >= n ? done() : requestAnimationFrame(f)); requestAnimationFrame(f); })""", n)

    def readout_changes(self, n: int, hang_guard: float = 120.0) -> tuple[float, float]:
        """Wait until the page's time readout has changed n times (new states reached the screen);
        (frames drawn per second, readout changes per second) meanwhile, for the log. hang_guard (s):
        only against a page that never changes (then TimeoutError), not a measure of speed."""
        rates = self.page.evaluate("""([n, ms]) => new Promise((done, fail) => {
            const el = [...document.querySelectorAll('p, div')].find(e => e.childElementCount === 0
                                                                        && e.innerText.startsWith('t = '));
            let changes = 0, frames = 0, last = el ? el.innerText : '';
            const t0 = performance.now();
            function tick() {
                frames++;
                if (el && el.innerText !== last) { changes++; last = el.innerText; }
                const s = (performance.now() - t0) / 1000;
                if (changes >= n) done([frames / s, changes / s]);
                else if (s * 1000 > ms) fail(new Error(`the time readout changed ${changes} times in ${s} s`));
                else requestAnimationFrame(tick);
            }
            requestAnimationFrame(tick);
        })""", [n, hang_guard * 1000])
        return tuple(rates)

    # -- reading the page ------------------------------------------------------------------------
    def shown_time(self) -> float:
        m = re.search(r"t = (-?[\d.]+) s", self.page.inner_text("body"))
        return float(m.group(1)) if m else float("nan")

    def set_time(self, t: float, timeout: float = 120.0) -> float:
        """Type a time into the slider's box (as a user does) and wait until the page shows it;
        timeout (s) is a hang guard only (a page that never moves), generous for a loaded machine."""
        # the slider's number box: the first NumberInput after the label in document order (an
        # ancestor-based locator sometimes found the panel's websocket-address box first)
        box = self.page.evaluate_handle("""() => {
            const label = [...document.querySelectorAll('label')].find(l => l.textContent.trim() === 'time (s)');
            return [...document.querySelectorAll('input[class*=NumberInput]')].find(
                i => label.compareDocumentPosition(i) & Node.DOCUMENT_POSITION_FOLLOWING); }""").as_element()
        if box is None:
            raise RuntimeError("no time box on the page (not a bag replay?)")
        end = time.monotonic() + timeout
        while time.monotonic() < end:          # typed again if a busy page dropped the first try
            box.fill(f"{t:.4f}")
            box.press("Enter")
            retry = time.monotonic() + 5.0
            while time.monotonic() < min(retry, end):
                if abs(self.shown_time() - t) < 2e-3:
                    self.frames()       # the poses came in the same batch as the time: drawn now
                    return self.shown_time()
                self.page.wait_for_timeout(100)
        raise TimeoutError(f"the page did not move to t = {t} (shows {self.shown_time()})")

    def table(self) -> dict:
        """The value table: {name: [numbers]} for joints (unit, q, q_d; the unit as text) and
        actuators (p_A, p_B, u)."""
        rows = self.page.evaluate("""() => [...document.querySelectorAll('table tr')].map(
            r => [...r.querySelectorAll('td')].map(c => c.innerText.trim()))""")
        out = {}
        for cells in rows:
            if len(cells) >= 3:
                out[cells[0]] = [float(c) if re.fullmatch(r"-?[\d.]+", c) else (c if c.isalpha() else float("nan"))
                                 for c in cells[1:]]
        return out

    def chart_legend(self, title: str) -> dict:
        """Hover at the right edge of the chart titled ``title`` (its newest point) and read uPlot's
        legend: {series label: value}."""
        chart = self.page.locator(".uplot", has=self.page.locator(".u-title", has_text=title)).first
        chart.scroll_into_view_if_needed()
        over = chart.locator(".u-over")
        box = over.bounding_box()
        self.page.mouse.move(box["x"] + box["width"] - 0.25, box["y"] + 0.5 * box["height"])
        self.frames()                   # uPlot updates its legend on the next frame after a move
        pairs = chart.evaluate("""u => [...u.querySelectorAll('.u-legend .u-series')].map(
            s => [s.querySelector('.u-label')?.innerText, s.querySelector('.u-value')?.innerText])""")
        self.page.mouse.move(5, 5)
        out = {}
        for label, value in pairs:
            try:
                out[label.strip()] = float(value.replace(",", ""))
            except (AttributeError, ValueError):
                out[(label or "").strip()] = float("nan")
        return out

    def toggle_machine(self) -> None:
        self.page.locator("xpath=//label[normalize-space(.)='machine']").click()
        self.page.wait_for_timeout(800)

    def screenshot(self, path=None) -> np.ndarray:
        """The page as an RGB array (and a PNG at ``path``)."""
        import cv2
        png = self.page.screenshot(path=str(path) if path else None)
        return cv2.cvtColor(cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)

    def scene_box(self) -> tuple[int, int, int, int]:
        """(x0, y0, x1, y1) of the 3D view not covered by the control panel."""
        panel = self.page.evaluate("""() => { const r = [...document.querySelectorAll('.uplot')][0]
            ?.closest('.mantine-Paper-root, [class*=Panel]')?.getBoundingClientRect(); return r ? r.left : null; }""")
        size = self.page.viewport_size
        x1 = int(panel) - 10 if panel else int(0.65 * size["width"])
        return 0, 0, x1, size["height"]

    def rates(self, seconds: float = 3.0) -> tuple[float, float]:
        """(frames the browser rendered per second — requestAnimationFrame —, times per second the
        page's time readout changed: the rate at which new states reach the screen)."""
        return tuple(self.page.evaluate("""(ms) => new Promise(done => {
            const el = [...document.querySelectorAll('p, div')].find(e => e.childElementCount === 0
                                                                        && e.innerText.startsWith('t = '));
            let changes = 0, frames = 0, last = el ? el.innerText : '';
            const t0 = performance.now();
            function tick() {
                frames++;
                if (el && el.innerText !== last) { changes++; last = el.innerText; }
                if (performance.now() - t0 < ms) requestAnimationFrame(tick);
                else { const s = (performance.now() - t0) / 1000; done([frames / s, changes / s]); }
            }
            requestAnimationFrame(tick);
        })""", seconds * 1000))

    def close(self) -> None:
        try:
            self.browser.close()
        finally:
            self._pw.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def changed_pixels(a: np.ndarray, b: np.ndarray, box, threshold: int = 40) -> int:
    """Pixels in ``box`` whose colour differs by more than ``threshold`` (sum over RGB)."""
    x0, y0, x1, y1 = box
    d = np.abs(a[y0:y1, x0:x1].astype(int) - b[y0:y1, x0:x1].astype(int)).sum(axis=2)
    return int((d > threshold).sum())


def install_hint() -> str:
    return ("no Chromium for the browser tests: `apt-get install chromium` (Debian), or set HYDRO_CHROMIUM; "
            "`make test` installs it when it can")


def run_view(args, env=None, log_path=None):
    """Start ``hydro view ARGS`` as a process (its own session); returns (Popen, log reader)."""
    import sys
    from pathlib import Path
    hydro = Path(sys.executable).with_name("hydro")
    log = open(log_path, "w") if log_path else subprocess.DEVNULL
    proc = subprocess.Popen([str(hydro), "view", *map(str, args)], stdout=log, stderr=subprocess.STDOUT,
                            env=env, start_new_session=True)
    return proc, (lambda: Path(log_path).read_text()) if log_path else (lambda: "")
