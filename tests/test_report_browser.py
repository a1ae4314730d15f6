"""The report in a real browser: headless Chromium loads ``report.html`` from a tiny run, its
script draws the trial, and the page makes no network request.

Skips only where no Chromium binary exists (``.ci/run`` installs Debian's ``chromium``).
Every check runs Chromium as a subprocess: ``--dump-dom`` (after a virtual-time budget, so the
script has run) for the DOM, ``--screenshot`` for the pixels and ``--log-net-log`` for the
requests. The browser makes requests of its own (a clock, an account check), which carry no
initiator; a request on the page's behalf carries the page's origin (``null`` for a file), and
:func:`test_the_net_log_sees_a_pages_requests` shows that such a request is seen.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import tiny_config
from prehension_rs import evolve
from prehension_rs.report import run_report, write_report

CHROMIUM = next(
    (p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None
)
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no chromium binary on PATH")

#: Requests the network stack would send (file: and data: are not among them).
NETWORK_URL = re.compile(r"^(?:https?|wss?|ftp)://", re.IGNORECASE)


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("browser") / "run"
    evolve(tiny_config(generations=2), out, progress=False, threads=1)
    return write_report(out / "report.html", run_report(out, threads=1))


def chromium(page: Path, work: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """Chromium, headless, on ``page`` with its own profile in ``work`` and a net log at
    ``work/net.json``; its background services off (they would not be the page's anyway)."""
    assert CHROMIUM is not None
    argv = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-extensions",
        "--disable-default-apps",
        f"--user-data-dir={work / 'profile'}",
        f"--log-net-log={work / 'net.json'}",
        "--virtual-time-budget=4000",
        *args,
        page.resolve().as_uri(),
    ]
    return subprocess.run(argv, capture_output=True, text=True, timeout=120, check=True)


def page_requests(net_log: Path) -> list[str]:
    """The network URLs requested on behalf of a page (an initiator that is an origin)."""
    log = json.loads(net_log.read_text("utf-8"))
    start = log["constants"]["logEventTypes"]["URL_REQUEST_START_JOB"]
    urls = []
    for event in log["events"]:
        params = event.get("params", {})
        if event["type"] != start or params.get("initiator") == "not an origin":
            continue
        if NETWORK_URL.match(str(params.get("url", ""))):
            urls.append(str(params["url"]))
    return urls


def test_the_page_renders_its_tables_and_viewer_and_fetches_nothing(
    report: Path, tmp_path: Path
) -> None:
    dom = chromium(report, tmp_path / "dom", "--dump-dom").stdout
    assert page_requests(tmp_path / "dom" / "net.json") == []
    replications = dom.split('<table class="replications">')[1].split("</table>")[0]
    assert replications.count("<tr>") == 2 and ">2/2</td>" in replications
    trials = dom.split('<table class="trials">')[1].split("</table>")[0]
    assert trials.count("<tr>") == 3
    canvas = re.search(r"<canvas[^>]*>", dom)
    assert canvas is not None
    tag = canvas.group(0)
    # The script writes these once it has drawn: the trace's frames and where it drew.
    assert 'data-frames="40"' in tag and 'data-frame="39"' in tag
    found = re.search(r'data-rect="(\d+),(\d+),(\d+),(\d+)"', tag)
    assert found is not None
    x, y, w, h = (int(v) for v in found.groups())
    assert (w, h) == (642, 482)
    assert re.search(r'id="frame-label"[^>]*>step 39 of 39, t = 0\.40 s', dom)

    shot = tmp_path / "shot" / "report.png"
    shot.parent.mkdir()
    chromium(report, shot.parent, f"--screenshot={shot}", f"--window-size=1100,{y + h + 40}")
    assert page_requests(shot.parent / "net.json") == []
    import matplotlib.image

    pixels = np.round(255 * matplotlib.image.imread(shot)[..., :3]).astype(np.int64)
    area = pixels[y + 2 : y + h - 2, x + 2 : x + w - 2].reshape(-1, 3)
    colours = np.unique(area, axis=0)
    assert len(colours) > 50, len(colours)
    # The table (tan), the arm (blue) and the object (orange) are all drawn.
    r, g, b = area.T
    assert np.mean((r > 120) & (g > 90) & (b < 110) & (r - b > 50)) > 0.05  # table
    assert np.sum((b > r + 40) & (b > 90)) > 500  # arm
    assert np.sum((r > 150) & (g > 50) & (g < 130) & (b < 40)) > 20  # object


#: Run after the viewer: scrub to frame 10, drag, press play, and report on <body>.
_DRIVE = """<script>
var c = document.getElementById("viewer"), s = document.getElementById("scrub");
s.value = "10"; s.dispatchEvent(new Event("input"));
var scrubbed = c.getAttribute("data-frame"), before = c.toDataURL();
c.dispatchEvent(new PointerEvent("pointerdown", {clientX: 100, clientY: 100, pointerId: 7}));
c.dispatchEvent(new PointerEvent("pointermove", {clientX: 170, clientY: 120, pointerId: 7}));
c.dispatchEvent(new PointerEvent("pointerup", {pointerId: 7}));
var turned = c.toDataURL() !== before;
document.getElementById("play").click();
setTimeout(function () {
  document.body.setAttribute("data-check", [scrubbed, turned, c.getAttribute("data-frame"),
    document.getElementById("play").textContent].join(","));
}, 150);
</script></body>"""


def test_the_viewer_scrubs_rotates_and_plays(report: Path, tmp_path: Path) -> None:
    page = tmp_path / "driven.html"
    page.write_text(report.read_text("utf-8").replace("</body>", _DRIVE), "utf-8")
    dom = chromium(page, tmp_path, "--dump-dom").stdout
    found = re.search(r'data-check="(\d+),(true|false),(\d+),(\w+)"', dom)
    assert found is not None, dom[-500:]
    scrubbed, turned, later, button = found.groups()
    assert scrubbed == "10" and turned == "true"
    # Playing from frame 10 at one frame per control step (10 ms): on, or at the end.
    assert int(later) > 10 and button in ("pause", "play")
    assert page_requests(tmp_path / "net.json") == []


def test_the_net_log_sees_a_pages_requests(tmp_path: Path) -> None:
    page = tmp_path / "probe.html"
    page.write_text(
        '<!DOCTYPE html><img src="http://127.0.0.1:9/probe.png">'
        '<script>fetch("https://probe.invalid/x").catch(function () {});</script>'
    )
    chromium(page, tmp_path, "--dump-dom")
    assert sorted(page_requests(tmp_path / "net.json")) == [
        "http://127.0.0.1:9/probe.png",
        "https://probe.invalid/x",
    ]
