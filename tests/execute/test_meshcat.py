"""Meshcat: bound to loopback only; the recorded HTML renders the scene in a real browser."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from .browser import chromium_binary, screenshot

pytestmark = [pytest.mark.drake, pytest.mark.slow]


def _listening(port: int) -> list[str]:
    """Local addresses (hex, as in /proc/net/tcp*) of sockets listening on ``port``."""
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        path = Path(table)
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            addr, hexport = fields[1].rsplit(":", 1)
            if int(hexport, 16) == port and fields[3] == "0A":  # 0A = LISTEN
                out.append(addr)
    return out


LOOPBACK = {"0100007F", "00000000000000000000000001000000"}  # 127.0.0.1, ::1


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc/net/tcp")
def test_meshcat_binds_loopback_only():
    from foon_drake.execute.simulate import make_meshcat

    meshcat = make_meshcat()
    url = meshcat.web_url()
    assert re.match(r"http://(localhost|127\.0\.0\.1):\d+", url), url
    addrs = _listening(meshcat.port())
    assert addrs, "Meshcat port not listening"
    assert set(addrs) <= LOOPBACK, f"Meshcat listens on {addrs} (not only loopback)"


def test_every_meshcat_in_the_package_is_built_for_loopback():
    """Source scan: each ``Meshcat(...)`` constructed in foon_drake passes host="localhost"."""
    root = Path(__file__).resolve().parents[2] / "foon_drake"
    calls = []
    for path in root.rglob("*.py"):
        for m in re.finditer(r"(?<![\w.])Meshcat\(([^)]*\)?)\)", path.read_text("utf-8")):
            calls.append((path.name, m.group(1)))
    assert calls, "no Meshcat construction found"
    bad = [c for c in calls if 'MeshcatParams(host="localhost")' not in c[1]]
    assert not bad, f"Meshcat built without a loopback host: {bad}"


# Block colours from plans/workcell.yaml, as RGB 0-255 (shading varies: match by dominance).
def _colour_masks(img: np.ndarray) -> dict[str, np.ndarray]:
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return {
        "O1 red": (r > 140) & (g < 70) & (b < 70),
        "O2 blue": (b > 140) & (r < 80) & (g < 130) & (b - g > 50),
        "O3 green": (g > 110) & (r < 80) & (b < 100) & (g - r > 50),
        "O4 orange": (r > 170) & (g > 90) & (g < 170) & (b < 60),
        "O5 purple": (r > 90) & (b > 120) & (g < 90),
    }


def test_recording_renders_in_headless_chromium(one_step_sim, tmp_path):
    binary = chromium_binary()
    if binary is None:
        pytest.skip("chromium unavailable: install it (apt-get install chromium) to check HTML")
    proc, out = one_step_sim
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads((out / "stacking_step1_result.json").read_text(encoding="utf-8"))
    html = out / result["html"]
    png = tmp_path / "shot.png"
    console = screenshot(binary, html, png)
    assert png.exists(), "no screenshot"
    assert console == [], f"browser console messages: {console[:5]}"
    import matplotlib.image as mpimg

    img = (mpimg.imread(png)[..., :3] * 255).astype(np.uint8)
    assert img.std() > 20, "blank page"
    counts = {k: int(m.sum()) for k, m in _colour_masks(img).items()}
    drawn = [k for k, n in counts.items() if n >= 30]
    assert len(drawn) >= 4, f"block colours in the screenshot: {counts}"
