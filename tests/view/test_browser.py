"""The 3-D view in a real browser: headless Chromium loads the page, its screenshot is not
blank and shows the robot (pixels of the links' blue, inside the canvas, off its border),
and the network log holds no request of the page that is not file: or data:.

Chromium comes from the system (``make setup-test`` installs Debian's ``chromium`` when
it is missing and apt-get can run). Without it these tests are skipped with the reason
in the summary, unless ``MODARM_REQUIRE_CHROMIUM=1``: then they fail.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest
from view_results import reached_design

from modarm.view import write_view

WIDTH, HEIGHT = 1200, 800
PANEL = 270   # the controls' width (page.py's #panel); the canvas is the rest
LINK_RGB = (47, 75, 170)   # viewer.js COLOR.link


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        path = shutil.which(name)
        if path:
            return path
    reason = ("CHROMIUM NOT FOUND: the 3-D view is not tested in a browser; install it "
              "(Debian: apt-get install -y chromium, or make setup-test as root)")
    if os.environ.get("MODARM_REQUIRE_CHROMIUM") == "1":
        pytest.fail(reason)
    pytest.skip(reason)


def run_chromium(url: str, folder: Path, *extra: str) -> subprocess.CompletedProcess:
    """Headless Chromium on ``url`` with no background services and its own profile."""
    profile = tempfile.mkdtemp(dir=folder, prefix="profile-")
    cmd = [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", "--hide-scrollbars", f"--user-data-dir={profile}",
           f"--window-size={WIDTH},{HEIGHT}", *extra, url]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180)


def screenshot(page: Path, folder: Path, fragment: str = "", name: str = "shot"):
    """(RGB image (H, W, 3) uint8, net-log events of the page) of ``page#fragment``."""
    import matplotlib.image

    png = folder / f"{name}.png"
    log = folder / f"{name}.netlog.json"
    url = page.resolve().as_uri() + (f"#{fragment}" if fragment else "")
    r = run_chromium(url, folder, f"--screenshot={png}", f"--log-net-log={log}",
                     "--net-log-capture-mode=Everything")
    assert png.exists(), f"no screenshot: {r.stderr[-2000:]}"
    img = (matplotlib.image.imread(png)[..., :3] * 255).round().astype(np.uint8)
    return img, page_requests(log)


def page_requests(log: Path) -> list[str]:
    """URLs of the requests a page made, from a Chromium net log: the URL_REQUEST_START_JOB
    events with a document's initiator (the browser's own background requests have
    ``"not an origin"``) or a network isolation key of a file:// page."""
    doc = json.loads(log.read_text(encoding="utf-8"))
    start = doc["constants"]["logEventTypes"]["URL_REQUEST_START_JOB"]
    urls = []
    for e in doc["events"]:
        p = e.get("params") or {}
        if e["type"] != start or "url" not in p:
            continue
        if p.get("initiator", "not an origin") != "not an origin" or "file://" in str(
                p.get("network_isolation_key", "")):
            urls.append(p["url"])
    return urls


def link_pixels(img: np.ndarray) -> np.ndarray:
    """Mask of the links' blue (shaded 0.45..1, maybe under a translucent obstacle or two):
    blue well above red and green, unlike the grey obstacles and the orange joints; green
    close to red (28 apart, less under grey), unlike the tool frame's blue axis (31, 119,
    180: 88 apart)."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (b >= 60) & (b - g >= 35) & (b - r >= 50) & (g - r <= 45)


def check_robot_in_view(img: np.ndarray, min_pixels: int = 800) -> None:
    assert img.shape == (HEIGHT, WIDTH, 3)
    canvas = img[:, PANEL + 2:]
    # not blank: many colours, a good share of the canvas not the white background
    assert len(np.unique(canvas.reshape(-1, 3), axis=0)) > 50
    assert (canvas.min(axis=2) < 240).mean() > 0.01
    mask = link_pixels(img)
    mask[:, :PANEL + 2] = False   # the controls (a slider's thumb is blue too)
    assert mask.sum() >= min_pixels, f"only {mask.sum()} pixels of the links' colour"
    ys, xs = np.nonzero(mask)
    assert xs.min() > PANEL + 4 and xs.max() < WIDTH - 3   # in the frame, off its border
    assert ys.min() > 2 and ys.max() < HEIGHT - 3


@pytest.fixture(scope="module")
def page(tmp_path_factory) -> Path:
    """A page of a design (failures swept at 15 degrees), an FTWS and a trajectory."""
    import modarm

    folder = tmp_path_factory.mktemp("browser")
    design = reached_design(folder / "d", points=2, obstacles=True)
    modarm.ftws("planar:1.5,1,1,1", order=1, plane="xy", grid=21).write(folder / "ftws.json")
    traj = {"schema": "modarm.trajectory/1", "robot": {"dh": {"convention": "standard",
            "rows": [{"d": 0, "a": 1, "alpha_deg": 0, "theta_offset_deg": 0}] * 3}},
            "path": [[1.5 * np.cos(t), 1.5 * np.sin(t)] for t in np.linspace(0, 6, 12)],
            "fault_tolerant": False, "reason": "a test", "theta_deg": [[30, 40, 50]] * 12}
    (folder / "traj.json").write_text(json.dumps(traj))
    return write_view([design, folder / "ftws.json", folder / "traj.json"],
                      folder / "view.html", step_deg=15.0)


def test_design_view_shows_the_robot_and_fetches_nothing(page, tmp_path):
    img, requests = screenshot(page, tmp_path)
    check_robot_in_view(img)
    assert all(u.startswith(("file:", "data:")) for u in requests), requests


@pytest.mark.parametrize("fragment", ["scene=1&point=2&fail=3&value=40",
                                      "scene=1&az=90&el=60"])
def test_failure_and_turned_views_show_the_robot(page, tmp_path, fragment):
    img, requests = screenshot(page, tmp_path, fragment)
    check_robot_in_view(img)
    assert requests == []
    if "fail=3" in fragment:   # the frozen joint in red
        r, g, b = (img[..., k].astype(int) for k in range(3))
        assert ((r > 170) & (g < 80) & (b < 80))[:, PANEL:].sum() > 30


def test_ftws_and_trajectory_views(page, tmp_path):
    img, _ = screenshot(page, tmp_path, "scene=2", "ftws")
    r, g, b = (img[..., k].astype(int) for k in range(3))
    green = (g > r + 30) & (g > b + 30)
    assert green[:, PANEL:].sum() > 2000   # the fault tolerant cells
    img, _ = screenshot(page, tmp_path, "scene=3&sample=5", "traj")
    check_robot_in_view(img, min_pixels=300)


def test_the_request_check_can_fail(tmp_path):
    """The net-log check sees a page's request (an image and a fetch, no CSP): the check
    above would have failed on them; with the view's CSP the same page makes none."""
    bad = tmp_path / "bad.html"
    bad.write_text('<html><body><img src="http://127.0.0.1:9/x.png">'
                   '<script>fetch("http://127.0.0.1:9/y")</script></body></html>')
    _, requests = screenshot(bad, tmp_path, name="bad")
    assert "http://127.0.0.1:9/x.png" in requests and "http://127.0.0.1:9/y" in requests
    csp = tmp_path / "csp.html"
    csp.write_text('<html><head><meta http-equiv="Content-Security-Policy" '
                   "content=\"default-src 'none'\"></head><body>"
                   '<img src="http://127.0.0.1:9/x.png"></body></html>')
    _, requests = screenshot(csp, tmp_path, name="csp")
    assert requests == []


def test_page_script_ran(page, tmp_path):
    """The renderer ran to its end in the browser (it marks the body with the number of
    polygons and lines drawn)."""
    r = run_chromium(page.resolve().as_uri(), tmp_path, "--dump-dom")
    import re

    m = re.search(r'<body data-drawn="(\d+)"', r.stdout)
    assert m is not None, r.stderr[-2000:]
    assert int(m.group(1)) > 200


def test_the_pixel_check_can_fail():
    """The screenshot check refuses a blank canvas, a robot too small, and a robot cut by
    the frame's border."""
    blank = np.full((HEIGHT, WIDTH, 3), 255, np.uint8)
    with pytest.raises(AssertionError):
        check_robot_in_view(blank)
    rng = np.random.default_rng(0)
    grey = rng.integers(100, 256, (HEIGHT, WIDTH, 1)).astype(np.uint8)
    scene = np.repeat(grey, 3, axis=2)   # busy (grey obstacles), no robot
    with pytest.raises(AssertionError):
        check_robot_in_view(scene)
    inside = scene.copy()
    inside[300:400, 600:700] = LINK_RGB
    check_robot_in_view(inside)
    cut = inside.copy()
    cut[300:400, WIDTH - 50:] = LINK_RGB
    with pytest.raises(AssertionError):
        check_robot_in_view(cut)
