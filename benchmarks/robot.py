"""The real-robot routes on the paper plans (issue 27): RAPID export and EGM streaming.

Plans both paper tasks with the two-arm schedule through the CLI (``foon-drake plan`` from
the shipped demonstrations, then ``foon-drake motion``; or takes TIMED.json files given
with ``--timed``), then for each:

* ``foon-drake export --rapid``: moves per arm, their median and shortest planned time, the
  WaitSyncTask hand-overs, and the modules replayed on their own clocks against the plan
  (tests/robot/test_rapid.py's reader);
* ``foon-drake stream`` into ``foon-drake egm-emulator`` (its own process, loopback): the
  targets received against the simulator's reference (largest difference), the robot
  cycles answered, the emulator's cycle and its jitter as measured where it sends.

    python benchmarks/robot.py [--timed A.json B.json] [--write]

Run it on an idle machine: the jitter is the machine's as much as the code's.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from benchmarks.motion import write_section  # noqa: E402

SECTION = "## Real-robot routes"
FOON = [sys.executable, "-m", "foon_drake"]


def plan(task: str, folder: Path) -> Path:
    demos = sorted(str(p) for p in (REPO / "plans" / "demos").glob("*.yaml"))
    p, t = folder / f"{task}.plan.json", folder / f"{task}.timed.json"
    subprocess.run(
        [
            *FOON,
            "plan",
            str(REPO / "plans/tasks" / f"{task}.yaml"),
            "--demos",
            *demos,
            "-o",
            str(p),
        ],
        check=True,
        cwd=REPO,
        capture_output=True,
    )
    subprocess.run(
        [*FOON, "motion", str(p), "-o", str(t), "--workers", "2", "--no-progress"],
        check=True,
        cwd=REPO,
        capture_output=True,
    )
    return t


def rapid_figures(timed_path: Path, folder: Path) -> dict:
    import re

    from foon_drake.workcell.model import ARMS, Arm
    from tests.robot.test_rapid import check_export

    programs = check_export(timed_path, folder)  # the replay's checks hold
    out = {}
    for arm in ARMS:
        text = (folder / f"FoonPlan_{'L' if arm is Arm.LEFT else 'R'}.mod").read_text()
        times = [float(x) for x in re.findall(r"\\T:=([0-9.]+)", text)]
        out[arm.word] = (len(times), statistics.median(times), min(times))
    out["syncs"] = len(programs[Arm.LEFT]["syncs"])
    return out


def egm_figures(timed_path: Path, folder: Path, port: int) -> dict:
    import numpy as np

    from tests.robot.conftest import Emulator
    from tests.robot.test_egm import received_equal_the_plan

    emu = Emulator(folder, port, "--start", str(timed_path), "--stop-when-idle", "0.3")
    start = time.perf_counter()
    r = subprocess.run(
        [*FOON, "stream", str(timed_path), "--egm", f"127.0.0.1:{port}"],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - start
    record = emu.result()
    assert r.returncode == 0, r.stderr
    stats = received_equal_the_plan(timed_path, record)  # every target equal (1e-6 rad)
    worst = max(st[3] for st in stats.values())
    answered = min(s[0] for s in stats.values())
    _, mean, jitter, _ = next(iter(stats.values()))
    sent = np.diff(record["left"]["sent_t"])
    return {
        "answered": answered,
        "cycle_ms": 1000 * mean,
        "jitter_ms": 1000 * jitter,
        "max_ms": 1000 * float(sent.max()),
        "error_rad": worst,
        "wall": wall,
        "stdout": r.stdout.strip(),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timed", nargs=2, metavar=("STACKING", "SHAPE"))
    parser.add_argument("--write", action="store_true", help="update docs/benchmarks.md")
    args = parser.parse_args()
    from tests.robot.conftest import free_udp_ports

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for k, task in enumerate(("stacking", "shape")):
            path = Path(args.timed[k]) if args.timed else plan(task, folder)
            doc = json.loads(path.read_text())
            rapid = rapid_figures(path, folder / f"rapid_{task}")
            port, _ = free_udp_ports(2)
            egm = egm_figures(path, folder, port)
            rows.append((task, doc["makespan"], rapid, egm))
    lines = [
        SECTION,
        "",
        f"`python benchmarks/robot.py {' '.join(sys.argv[1:])}` ({platform.machine()}, 2 cores, "
        f"{time.strftime('%Y-%m-%d')}): both paper plans with the two-arm schedule "
        "(TIMED.json from `foon-drake motion` of this checkout, 2 workers). RAPID: "
        "`foon-drake export --rapid` with plans/robot.yaml (via points within 0.5 deg of the "
        "path), the modules replayed on their own clocks by tests/robot/test_rapid.py's reader "
        "(every check of that test holds). EGM: `foon-drake stream` into `foon-drake "
        "egm-emulator` on loopback, two processes; *answered*: the robot cycles that got their "
        "own target (a late answer skips a target, the plan's clock stays the robot's); cycle "
        "and jitter (standard deviation) of the emulator's 4 ms sends; *error*: the largest "
        "difference of a received target from the simulator's reference at its cycle.",
        "",
        "| plan | makespan s | RAPID moves right / left | median / shortest move s | "
        "WaitSyncTask | EGM answered | cycle ms | jitter ms | longest cycle ms | error rad | "
        "stream wall s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for task, makespan, rapid, egm in rows:
        lines.append(
            f"| {task} | {makespan:.4f} | {rapid['right'][0]} / {rapid['left'][0]} | "
            f"{rapid['left'][1]:.3f} / {min(rapid['left'][2], rapid['right'][2]):.3f} | "
            f"{rapid['syncs']} | {100 * egm['answered']:.1f} % | {egm['cycle_ms']:.3f} | "
            f"{egm['jitter_ms']:.3f} | {egm['max_ms']:.2f} | {egm['error_rad']:.1e} | "
            f"{egm['wall']:.2f} |"
        )
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write:
        write_section(text, heading=SECTION)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
