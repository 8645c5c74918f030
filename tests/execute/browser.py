"""Open a standalone HTML page in headless Chromium and take a screenshot (test helper)."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

CANDIDATES = ("/usr/lib/chromium/chromium", "chromium", "chromium-browser", "google-chrome")


def chromium_binary() -> str | None:
    """The real Chromium binary (Debian's lib folder first: its wrapper warns on stderr)."""
    for name in CANDIDATES:
        path = name if Path(name).is_file() else shutil.which(name)
        if path:
            return path
    return None


def screenshot(binary: str, html: Path, png: Path, budget_ms: int = 6000) -> list[str]:
    """Render ``html`` (file: URL, software WebGL) into ``png``; returns console log lines."""
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.run(
            [
                binary,
                "--headless",
                "--no-sandbox",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
                f"--user-data-dir={profile}",
                "--window-size=1024,768",
                f"--virtual-time-budget={budget_ms}",
                "--enable-logging=stderr",
                "--v=0",
                f"--screenshot={png}",
                html.resolve().as_uri(),
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
    return [line for line in proc.stderr.splitlines() if "CONSOLE" in line]
