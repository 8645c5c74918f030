"""W_SR as a measured success rate: ``foon-drake measure --trials N`` on the paper's FOON.

    python benchmarks/trials.py [--trials 20] [--seed 0] [--cache DIR] [--write]

Learns the universal FOON from plans/demos (23 units), runs ``foon-drake measure U.json -o
W.yaml --trials N`` (plans/trials.yaml) into a cache folder, and prints (``--write``: into
docs/benchmarks.md, "## Physics trials") per unit the duration, k / N, W_SR = (k + 1) /
(N + 2) with its Wilson 95 % interval, the paper's guessed W_SR (plans/weights/paper.yaml)
and the causes of the failed trials, plus the wall time per trial.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.motion import write_section  # noqa: E402

HEADING = "## Physics trials: W_SR measured"


def _cli(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "foon_drake", *args], check=True, cwd=REPO)


def run(trials: int, seed: int, cache: Path, work: Path) -> str:
    import yaml

    from foon_drake.foon.io import load_and_merge
    from foon_drake.foon.weights import load_weight_table
    from foon_drake.measure.randomisation import load_randomisation

    foon_path, out = work / "U.json", work / "W.yaml"
    demos = sorted(str(p) for p in (REPO / "plans" / "demos").glob("*.yaml"))
    _cli("learn", *demos, "-o", str(foon_path))
    t0 = time.perf_counter()
    _cli(
        "measure",
        str(foon_path),
        "-o",
        str(out),
        "--trials",
        str(trials),
        "--seed",
        str(seed),
        "--cache",
        str(cache),
        "--no-progress",
    )
    wall = time.perf_counter() - t0
    doc = yaml.safe_load(out.read_text(encoding="utf-8"))
    table = load_weight_table(str(out))  # the weight table loader reads what measure wrote
    paper = load_weight_table(str(REPO / "plans" / "weights" / "paper.yaml"))
    foon = load_and_merge([str(foon_path)])
    units = {u.label: u for u in foon.units}
    spec = load_randomisation()
    stats = _trial_seconds(cache, foon, trials, seed, spec)
    rows = []
    fragile = []
    for e in doc["units"]:
        u = units[e["unit"]]
        tr = e.get("trials")
        sr = table.of(u).success_rate
        t = e["note"].split(";")[0].removeprefix("T = ").removesuffix(" s")
        if tr is None:
            rows.append(
                f"| {u.motion.label} | - | - | {sr} | - | {paper.of(u).success_rate} | "
                f"{e['note']} |"
            )
            continue
        causes = ", ".join(f"{c} {k}" for c, k in tr["failures"].items()) or "-"
        rows.append(
            f"| {u.motion.label} | {t} | {tr['successes']}/{tr['n']} | {sr:.3f} | "
            f"[{tr['low']:.3f}, {tr['high']:.3f}] | {paper.of(u).success_rate} | {causes} |"
        )
        if tr["first_failure"]:
            fragile.append(f"* {u.motion.label} ({causes}): {tr['first_failure']}")
    k = sum(e["trials"]["successes"] for e in doc["units"] if "trials" in e)
    n = sum(e["trials"]["n"] for e in doc["units"] if "trials" in e)
    lines = [
        HEADING,
        "",
        f"`python {' '.join(sys.argv)}` (the universal FOON of plans/demos/*.yaml, 23 units; "
        f"`foon-drake measure U.json -o W.yaml --trials {trials} --seed {seed}` with "
        f"plans/trials.yaml: {_spec_line(spec)}; 1 process, 2 cores shared with other "
        "jobs). W_SR = (k + 1) / (N + 2) of k successes in N "
        "trials, Wilson 95 % interval of the success probability; the paper's W_SR are its "
        "guesses by step kind (plans/weights/paper.yaml). docs/trials.md.",
        "",
        f"Whole command {wall:.0f} s; {n} trials, {k} succeeded; physics "
        f"{stats['wall']:.1f} s wall for {stats['sim']:.1f} s simulated: "
        f"{stats['wall'] / max(stats['n'], 1):.2f} s per trial "
        f"({stats['wall'] / max(stats['sim'], 1e-9):.2f} wall s per simulated s, "
        f"over the {stats['n']} trials as they ran; a unit's trials taken from the cache "
        "keep their first run's times).",
        "",
        "| unit | T s | k / N | W_SR | 95 % | paper W_SR | failed trials |",
        "|---|---|---|---|---|---|---|",
        *rows,
        "",
        "Fragile units (the first failed trial of each):" if fragile else "No trial failed.",
        "",
        *fragile,
        "",
    ]
    return "\n".join(lines)


def _spec_line(spec) -> str:
    def d(x, unit, f=1.0):
        if x.kind == "none":
            return "none"
        what = "+-" if x.kind == "uniform" else "sigma "
        return f"{what}{x.scale * f:g} {unit}".strip()

    return (
        f"block position {d(spec.position, 'mm', 1e3)}, yaw {d(spec.yaw, 'deg', 57.29578)}, "
        f"friction and mass x (1 {d(spec.friction, '')}) / (1 {d(spec.mass, '')}), joint "
        f"offsets {d(spec.joint_offset, 'deg', 57.29578)}, PD gains x (1 {d(spec.gain, '')})"
    )


def _trial_seconds(cache: Path, foon, trials: int, seed: int, spec) -> dict:
    """Wall and simulated seconds of the stored trials of this run's units (found under
    their trial keys; each trial records both, measured when it ran)."""
    from foon_drake.execute.config import load_sim_config as sim_config
    from foon_drake.measure.cache import MeasureCache
    from foon_drake.measure.units import unit_keys
    from foon_drake.measure.with_trials import trial_key
    from foon_drake.motion.candidates.taught import load_taught
    from foon_drake.motion.config import load_motion_config
    from foon_drake.workcell.layout import DEFAULT_LAYOUT, load_layout

    store, sim = MeasureCache(cache), sim_config()
    keys = unit_keys(foon, load_layout(DEFAULT_LAYOUT), load_motion_config(), load_taught())
    wall = simulated = 0.0
    n = 0
    for key in keys.values():
        body = store.get_doc("trials", trial_key(key, spec, trials, seed, sim))
        for t in (body or {}).get("trials", []):
            wall += t["wall_seconds"]
            simulated += t["sim_seconds"]
            n += 1
    return {"wall": wall, "sim": simulated, "n": n}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cache", type=Path, default=None, help="default: a fresh folder")
    parser.add_argument("--write", action="store_true", help="update docs/benchmarks.md")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cache = args.cache or Path(tmp) / "cache"
        text = run(args.trials, args.seed, cache, Path(tmp))
    print(text)
    if args.write:
        write_section(text, heading=HEADING)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
