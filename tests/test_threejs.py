"""The exported GLB in three.js (npm ``three``, tools/three_probe.html) in headless Chromium: the skinned
character plays the clip, and its silhouette at a time matches Mien's own deformation at that time (and
not the rest pose). Skipped with a reason where Chromium or the npm package is missing (.ci/run installs
Debian's ``chromium``; ``make test`` runs ``npm ci`` in tools/)."""

from __future__ import annotations

import base64
import functools
import http.server
import io
import re
import shutil
import subprocess
import threading
from pathlib import Path
from urllib.parse import urlencode

import numpy as np
import pytest

import facecore as fc
from app.export.skinned import write_skinned
from app.render.camera import Camera

ROOT = Path(__file__).resolve().parents[1]
TOOLS = ROOT / "tools"
CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)),
                None)
SIZE = 256

pytestmark = [
    pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install chromium); .ci/run "
                                                "installs it"),
    pytest.mark.skipif(not (TOOLS / "node_modules" / "three").is_dir(),
                       reason="three.js is missing: run 'npm ci' in tools/ (make test does)"),
]


class _Handler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:  # noqa: A002 (the base class's name)
        pass  # no line per request on stderr


def _serve(folder: Path) -> tuple[http.server.ThreadingHTTPServer, int]:
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Handler, directory=str(folder)))
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    return srv, int(srv.server_address[1])


def _three_silhouette(folder: Path, glb: str, t: float, cam: Camera) -> tuple[np.ndarray, dict[str, str]]:
    from PIL import Image

    assert CHROMIUM is not None
    near, far = cam.near_far()
    query = urlencode({"file": glb, "t": f"{t:g}", "w": SIZE, "h": SIZE, "fov": cam.fov_deg, "near": near,
                       "far": far, "eye": ",".join(f"{x:.7f}" for x in cam.eye()),
                       "target": ",".join(f"{x:.7f}" for x in cam.target)})
    srv, port = _serve(folder)
    try:
        proc = subprocess.run([CHROMIUM, "--headless=new", "--no-sandbox", "--use-angle=swiftshader",
                               "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist", "--disable-dev-shm-usage",
                               "--virtual-time-budget=120000", "--dump-dom",
                               f"http://127.0.0.1:{port}/three_probe.html?{query}"],
                              capture_output=True, text=True, timeout=300)
    finally:
        srv.shutdown()
    attrs = dict(re.findall(r'data-([a-z]+)="([^"]*)"', proc.stdout))
    assert "error" not in attrs, attrs["error"][:2000]
    assert "result" in attrs, proc.stdout[-2000:] + proc.stderr[-2000:]
    png = base64.b64decode(attrs["result"].split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(png)).convert("L")) > 127, attrs


def _mien_silhouette(face: fc.Face, r: np.ndarray, cam: Camera) -> np.ndarray:
    """Mien's own deformation projected through the same camera, triangles filled."""
    from PIL import Image, ImageDraw

    xy = cam.project(fc.deform(face, r), (SIZE, SIZE)) + 0.5  # pixel centres -> PIL's corner coordinates
    im = Image.new("L", (SIZE, SIZE), 0)
    draw = ImageDraw.Draw(im)
    for tri in face.faces:
        draw.polygon([tuple(xy[i]) for i in tri], fill=255)
    return np.asarray(im) > 127


def _misses(three: np.ndarray, ours: np.ndarray) -> int:
    """Pixels where the two disagree, not counting a one-pixel band along Mien's outline (rasterisers
    differ in which edge pixels they fill)."""
    from scipy import ndimage

    band = ndimage.binary_dilation(ours) & ~ndimage.binary_erosion(ours)
    return int(np.sum((three ^ ours) & ~band))


def test_threejs_plays_the_skinned_glb_as_mien_deforms(tmp_path: Path) -> None:
    face = fc.default_face()
    t = np.linspace(0.0, 1.0, 11)
    v = np.zeros((len(t), fc.N_CONTROLS))
    ramp = np.sin(np.linspace(0, np.pi / 2, len(t)))
    for name, peak in [("jaw_open", 1.0), ("head_pitch", 20.0), ("head_yaw", 15.0), ("tongue_raise", 0.6),
                       ("orbicularis_oris", 0.8), ("zygomatic_major_l", 0.3)]:
        v[:, fc.INDEX[name]] = peak * ramp
    write_skinned(tmp_path / "take.glb", face, t, v, name="take", normals=False, check=False)
    (tmp_path / "node_modules").symlink_to(TOOLS / "node_modules")
    shutil.copy(TOOLS / "three_probe.html", tmp_path / "three_probe.html")
    cam = Camera.framed(face, "side", aspect=1.0)
    three, attrs = _three_silhouette(tmp_path, "take.glb", 1.0, cam)
    assert int(attrs["skinned"]) >= 1 and attrs["morphs"] == "26" and attrs["clips"] == "1"
    at_end = _misses(three, _mien_silhouette(face, v[-1], cam))
    at_rest = _misses(three, _mien_silhouette(face, v[0], cam))
    area = int(three.sum())
    assert area > 0.2 * SIZE * SIZE
    # the same silhouette as Mien's at that time, outside a one-pixel band; clearly not the rest pose's
    print(f"three.js vs Mien: {at_end} pixels apart at t = 1 s, {at_rest} from the rest pose, of {area}")
    assert at_end <= 0.002 * area, (at_end, area)
    assert at_rest >= 20 * max(at_end, 5), (at_rest, at_end)
