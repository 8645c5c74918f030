"""Bad inputs and hostile output paths against every command (issue 13, classes 1-11).

Each case runs the real CLI in-process on files written into a fresh folder and asserts:
the exit status; exactly one line on stderr, naming the file (or the goal, for "no plan");
no traceback; and that nothing in the folder was created, removed or changed (every entry's
type, content and link target are compared before and after).
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from foon_drake.cli import main
from foon_drake.limits import MAX_DEMO_STEPS, MAX_PLAN_STEPS, MAX_YAML_CHARS
from tests.execute.test_inputs import minimal

REPO = Path(__file__).resolve().parents[1]
PLANS = REPO / "plans"
DEMOS = [str(p) for p in sorted((PLANS / "demos").glob("*.yaml"))]
STACKING = str(PLANS / "tasks" / "stacking.yaml")
SHAPE = str(PLANS / "tasks" / "shape.yaml")
DEMO1 = str(PLANS / "demos" / "stacking_1.yaml")
PAPER_WEIGHTS = (PLANS / "weights" / "paper.yaml").read_text(encoding="utf-8")
SIMULATION = (PLANS / "simulation.yaml").read_text(encoding="utf-8")

FIFO, FOLDER = object(), object()  # special file contents


@dataclass
class Link:
    target: str


GOOD_DEMO = """task: stacking
goal: {G5: [O1, O2, O3]}
steps:
  - {action: pick_place, part: O1, to: G5}
  - {action: pick_place, part: O2, to: G5}
  - {action: pick_place, part: O3, to: G5}
"""


def timed_json(edit=None) -> str:
    """A TIMED.json (the one-step document of tests/execute/test_inputs.py), edited."""
    doc = copy.deepcopy(minimal())
    if edit is not None:
        edit(doc)
    return json.dumps(doc)


def plan_json(steps: int = 1, **extra) -> str:
    step = {"action": "pick_place", "part": "O1", "from": "stock", "to": "G5", **extra}
    return json.dumps({"task": "t", "plan": {"steps": [step] * steps}})


def demo_with_steps(n: int) -> str:
    return (
        "task: s\ngoal: {G1: [O1]}\nsteps:\n" + "  - {action: pick_place, part: O1, to: G1}\n" * n
    )


def demo_steps_tall() -> str:
    return "  - {action: pick_place, part: O4, to: G5}\n"


def nested_yaml(depth: int) -> str:
    return "task: stacking\ngoal: " + "[" * depth + "]" * depth + "\n"


def set_q(value: float, joint: int = 0, row: int = 1):
    def edit(d):
        d["trajectory"]["q"] = [list(r) for r in d["trajectory"]["q"]]
        d["trajectory"]["q"][row][joint] = value

    return edit


FOON111 = (
    "# Source:\thttps://example.org/foon-111/0001.txt\n"
    "//\n"
    "O1\tmixing bowl\t0\n"
    "S1\tempty\n"
    "O2\tspoon\t1\n"
    "S2\tclean\n"
    "M1\tattach\tAssumed\tAssumed\n"
    "O1\tmixing bowl\t0\n"
    "S3\tcontains\t{spoon}\n"
    "//\n"
)


@dataclass
class Case:
    id: str
    cls: int  # the class (1-11)
    argv: list[str]  # "{d}" is the case's folder
    files: dict[str, object] = field(default_factory=dict)
    says: str = ""
    names: str | None = "{d}"  # must appear in the error line; None: no file to name
    code: int = 2


def o(name: str) -> str:
    return "{d}/" + name


CASES = [
    # 1. output paths: refused before any work, left as they were
    Case("learn -o FIFO", 1, ["learn", DEMO1, "-o", o("f.json")], {"f.json": FIFO}, "is a FIFO"),
    Case("record -o FIFO", 1, ["record", DEMO1, "-o", o("f.csv")], {"f.csv": FIFO}, "is a FIFO"),
    Case(
        "record duplicate key",
        3,
        ["record", o("d.yaml"), "-o", o("r.csv")],
        {"d.yaml": GOOD_DEMO.replace("task: stacking", "task: stacking\ntask: again")},
        "task",
    ),
    Case(
        "segment bad bytes",
        2,
        ["segment", o("r.csv"), "-o", o("d.yaml")],
        {"r.csv": b"t,part,x,y,z,qw,qx,qy,qz\n\xff\n"},
        "cannot read",
    ),
    Case(
        "segment unknown part",
        4,
        ["segment", o("r.csv"), "-o", o("d.yaml")],
        {"r.csv": "t,part,x,y,z,qw,qx,qy,qz\n0,O9-1,0,0,0,1,0,0,0\n"},
        "unknown part type 'O9'",
    ),
    Case(
        "learn -o symlink to FIFO",
        1,
        ["learn", DEMO1, "-o", o("l.json")],
        {"f": FIFO, "l.json": Link("f")},
        "is a FIFO",
    ),
    Case(
        "convert OUT is a folder",
        1,
        ["convert", o("u.json"), o("out.json")],
        {"u.json": "{}", "out.json": FOLDER},
        "is a folder",
    ),
    Case(
        "show -o under a file",
        1,
        ["show", DEMO1, "-o", o("afile/fig.svg")],
        {"afile": "x"},
        "is not a folder",
    ),
    Case(
        "plan -o in /proc",
        1,
        ["plan", STACKING, "--demos", *DEMOS, "-o", "/proc/foon-drake-test.json"],
        {},
        "cannot write in /proc",
        names="/proc/foon-drake-test.json",
    ),
    Case("reproduce -o a file", 1, ["reproduce", "-o", o("afile")], {"afile": "x"}, "is a file"),
    Case("workcell --html FIFO", 1, ["workcell", "--html", o("w.html")], {"w.html": FIFO}, "FIFO"),
    Case(
        "motion -o a folder",
        1,
        ["motion", o("p.json"), "-o", o("t.json"), "--no-progress"],
        {"p.json": plan_json(), "t.json": FOLDER},
        "is a folder",
    ),
    Case(
        "measure -o FIFO",
        1,
        ["measure", DEMO1, "-o", o("w.yaml"), "--no-progress"],
        {"w.yaml": FIFO},
        "is a FIFO",
    ),
    Case(
        "measure --cache a file",
        1,
        ["measure", DEMO1, "-o", o("w.yaml"), "--cache", o("afile"), "--no-progress"],
        {"afile": "x"},
        "is a file, not a folder",
    ),
    Case(
        "measure --cache in /proc",
        1,
        ["measure", DEMO1, "-o", o("w.yaml"), "--cache", "/proc/self/foon-drake-cache"],
        {},
        "cannot write in /proc",
        names="/proc/self/foon-drake-cache",
    ),
    Case(
        "motion --cache and --no-cache",
        1,
        ["motion", o("p.json"), "-o", o("t.json"), "--cache", o("c"), "--no-cache"],
        {"p.json": plan_json()},
        "choose one",
        names=None,
    ),
    Case(
        "motion --cache a file",
        1,
        ["motion", o("p.json"), "-o", o("t.json"), "--cache", o("afile")],
        {"p.json": plan_json(), "afile": "x"},
        "is a file",
    ),
    Case(
        "run --cache in /proc",
        1,
        ["run", STACKING, "--demos", *DEMOS, "--cache", "/proc/self/foon-drake-store"],
        {},
        "cannot write in /proc",
        names="/proc/self/foon-drake-store",
    ),
    Case(
        "measure --cache and --no-cache",
        1,
        ["measure", DEMO1, "-o", o("w.yaml"), "--cache", o("c"), "--no-cache"],
        {},
        "choose one",
        names=None,
    ),
    Case(
        "simulate -o a file",
        1,
        ["simulate", o("t.json"), "-o", o("afile"), "--no-progress"],
        {"t.json": timed_json(), "afile": "x"},
        "is a file, not a folder",
    ),
    Case(
        "run -o FIFO",
        1,
        ["run", STACKING, "--demos", *DEMOS, "-o", o("fifo"), "--no-progress"],
        {"fifo": FIFO},
        "is a FIFO, not a folder",
    ),
    Case("demo -o a file", 1, ["demo", "-o", o("afile")], {"afile": "x"}, "is a file"),
    # 2. bytes and numbers
    Case(
        "plan --foon undecodable",
        2,
        ["plan", STACKING, "--foon", o("u.json")],
        {"u.json": b'{"format": "\xff"}'},
        "not UTF-8",
    ),
    Case(
        "learn text FOON undecodable",
        2,
        ["learn", o("u.txt")],
        {"u.txt": b"O1\tO1\t1\nS1\tin\t[st\xffock]\n"},
        "line 2: not UTF-8",
    ),
    Case(
        "simulate 1e400",
        2,
        ["simulate", o("t.json"), "-o", o("out")],
        {"t.json": timed_json().replace('"total_duration": 1.0', '"total_duration": 1e400')},
        "too large for a float",
    ),
    Case(
        "motion 5000-digit integer",
        2,
        ["motion", o("p.json"), "-o", o("t.json")],
        {"p.json": plan_json(index=0).replace('"index": 0', '"index": ' + "9" * 5000)},
        "integer with 5000 digits",
    ),
    Case(
        "convert JSON 100,000 deep",
        2,
        ["convert", o("d.json"), o("d.txt")],
        {"d.json": "[" * 100_000 + "]" * 100_000},
        "nested deeper",
    ),
    Case(
        "learn YAML 20,000 deep",
        2,
        ["learn", o("d.yaml")],
        {"d.yaml": nested_yaml(20_000)},
        "nesting depth",
    ),
    Case(
        "learn YAML 100 deep",
        2,
        ["learn", o("d.yaml")],
        {"d.yaml": nested_yaml(100)},
        "nested deeper than 64",
    ),
    Case(
        "workcell --layout undecodable",
        2,
        ["workcell", "--layout", o("l.yaml")],
        {"l.yaml": b"workbench: \xff\n"},
        "not UTF-8",
    ),
    Case(
        "measure --base undecodable",
        2,
        ["measure", DEMO1, "-o", o("w.yaml"), "--base", o("b.yaml")],
        {"b.yaml": b"defaults: \xfe\n"},
        "not UTF-8",
        names="{d}/b.yaml",
    ),
    Case(
        "plan --weights 1.0e+400",
        2,
        ["plan", STACKING, "--demos", DEMO1, "--weights", o("w.yaml")],
        {"w.yaml": PAPER_WEIGHTS.replace("efficiency: 0.95", "efficiency: 1.0e+400", 1)},
        "too large for a float",
    ),
    # 3. duplicate keys
    Case(
        "learn goal twice",
        3,
        ["learn", o("d.yaml")],
        {"d.yaml": GOOD_DEMO.replace("steps:", "goal: {G1: [O1]}\nsteps:")},
        "line 3: key 'goal' given twice (first at line 2)",
    ),
    Case(
        "learn step key twice",
        3,
        ["learn", o("d.yaml")],
        {"d.yaml": GOOD_DEMO.replace("part: O2, to: G5", "part: O2, part: O3, to: G5")},
        "key 'part' given twice",
    ),
    Case(
        "learn steps twice",
        3,
        ["learn", o("d.yaml")],
        {"d.yaml": GOOD_DEMO + "steps: []\n"},
        "key 'steps' given twice",
    ),
    Case(
        "plan goal cell twice",
        3,
        ["plan", o("g.yaml"), "--demos", *DEMOS],
        {"g.yaml": "task: stacking\ngoal: {G5: [O1, O2, O3], G5: [O1]}\n"},
        "key 'G5' given twice",
    ),
    Case(
        "plan weight kind twice",
        3,
        ["plan", STACKING, "--demos", *DEMOS, "--weights", o("w.yaml")],
        {
            "w.yaml": PAPER_WEIGHTS.replace(
                "defaults:\n", "defaults:\n  switch: {success_rate: 1, efficiency: 1}\n"
            )
        },
        "key 'switch' given twice",
    ),
    Case(
        "convert JSON key twice",
        3,
        ["convert", o("u.json"), o("u.txt")],
        {"u.json": '{"format": "foon-drake", "version": 1, "units": [], "units": []}'},
        "key 'units' given twice",
    ),
    # 4. shapes
    Case(
        "plan overrides: 5",
        4,
        ["plan", STACKING, "--demos", DEMO1, "--weights", o("w.yaml")],
        {"w.yaml": PAPER_WEIGHTS.split("overrides:")[0] + "overrides: 5\n"},
        "'overrides' must be a list",
    ),
    Case(
        "plan units: 7",
        4,
        ["plan", STACKING, "--demos", DEMO1, "--weights", o("w.yaml")],
        {"w.yaml": PAPER_WEIGHTS + "units: 7\n"},
        "'units' must be a list",
    ),
    Case(
        "plan match part: [1, 2]",
        4,
        ["plan", STACKING, "--demos", DEMO1, "--weights", o("w.yaml")],
        {
            "w.yaml": PAPER_WEIGHTS.split("overrides:")[0]
            + "overrides:\n  - match: {part: [1, 2]}\n    efficiency: 0.5\n"
        },
        "expected a list of part names",
    ),
    Case(
        "simulate total_duration x",
        4,
        ["simulate", o("t.json"), "-o", o("out")],
        {"t.json": timed_json(lambda d: d.update(total_duration="x"))},
        "total_duration",
    ),
    Case(
        "simulate total_duration null",
        4,
        ["simulate", o("t.json"), "-o", o("out")],
        {"t.json": timed_json(lambda d: d.update(total_duration=None))},
        "total_duration",
    ),
    Case(
        "simulate step parts 5",
        4,
        ["simulate", o("t.json"), "-o", o("out")],
        {"t.json": timed_json(lambda d: d["steps"][0].update(parts=5))},
        "steps[0].parts",
    ),
    Case(
        "convert motion is a list",
        4,
        ["convert", o("u.json"), o("u.txt")],
        {"u.json": json.dumps({"format": "foon-drake", "version": 1, "units": [{"motion": []}]})},
        "unit 1",
    ),
    Case(
        "track a folder that is not a camera recording",
        4,
        ["track", o("cam"), "-o", o("r.csv")],
        {"cam/notes.txt": "x"},
        "not a camera recording",
    ),
    Case(
        "track without its calibration",
        4,
        ["track", o("cam"), "-o", o("r.csv")],
        {"cam/frames.csv": "t,frame\n", "cam/color": FOLDER},
        "missing camera calibration",
    ),
    # 5. physics input
    Case(
        "simulate joint at 10 rad",
        5,
        ["simulate", o("t.json"), "-o", o("out")],
        {"t.json": timed_json(set_q(10.0))},
        "joint yumi_joint_1_r at t = 0.5000 s: 10 is outside its limits",
    ),
    Case(
        "simulate joint listed twice",
        5,
        ["simulate", o("t.json"), "-o", o("out")],
        {
            "t.json": timed_json(
                lambda d: d["trajectory"]["joint_names"].__setitem__(
                    1, d["trajectory"]["joint_names"][0]
                )
            )
        },
        "joint 'yumi_joint_1_r' is listed twice",
    ),
    Case(
        "simulate unknown joint",
        5,
        ["simulate", o("t.json"), "-o", o("out")],
        {"t.json": timed_json(lambda d: d["trajectory"]["joint_names"].__setitem__(0, "elbow"))},
        "unknown joint 'elbow'",
    ),
    Case(
        "simulate last t 1e7",
        5,
        ["simulate", o("t.json"), "-o", o("out")],
        {"t.json": timed_json(lambda d: d["trajectory"].update(t=[0.0, 0.5, 1e7]))},
        "lasts 1e+07 s; at most 600 s",
    ),
    Case(
        "simulate too fast",
        5,
        ["simulate", o("t.json"), "-o", o("out")],
        {"t.json": timed_json(set_q(2.0))},
        "exceeds its velocity limit",
    ),
    Case(
        "simulate time goes back",
        5,
        ["simulate", o("t.json"), "-o", o("out")],
        {"t.json": timed_json(lambda d: d["trajectory"].update(t=[0.0, 0.5, 0.4]))},
        "t = 0.4 s after 0.5 s",
    ),
    Case(
        "clearance joint at 10 rad",
        5,
        ["clearance", o("t.json")],
        {"t.json": timed_json(set_q(10.0))},
        "joint yumi_joint_1_r at t = 0.5000 s: 10 is outside its limits",
    ),
    Case(
        "clearance --rate 0",
        5,
        ["clearance", o("t.json"), "--rate", "0"],
        {"t.json": timed_json()},
        "--rate must be a number of Hz in (0, 1000]",
        names=None,
    ),
    # 6. configuration files
    Case(
        "demo --sim-config time_step 0",
        6,
        ["demo", "--kinematic", "-o", o("out"), "--sim-config", o("s.yaml")],
        {"s.yaml": SIMULATION.replace("time_step: 0.002", "time_step: 0")},
        "plant.time_step: must be in (0, 0.01], got 0",
    ),
    Case(
        "simulate --sim-config publish_rate NaN",
        6,
        ["simulate", o("t.json"), "-o", o("out"), "--sim-config", o("s.yaml")],
        {
            "t.json": timed_json(),
            "s.yaml": SIMULATION.replace("publish_rate: 30.0", "publish_rate: .nan"),
        },
        "recording.publish_rate",
        names="{d}/s.yaml",
    ),
    Case(
        "run --sim-config contact model",
        6,
        ["run", STACKING, "--demos", *DEMOS, "-o", o("out"), "--sim-config", o("s.yaml")],
        {"s.yaml": SIMULATION.replace("contact_model: hydro", "contact_model: magic_hydro")},
        "plant.contact_model",
    ),
    Case(
        "motion --motion-config max_duration NaN",
        6,
        ["motion", o("p.json"), "-o", o("t.json"), "--motion-config", o("m.yaml")],
        {"p.json": plan_json(), "m.yaml": "trajopt: {max_duration: .nan}\n"},
        "trajopt.max_duration",
        names="{d}/m.yaml",
    ),
    # 7. sizes
    Case(
        "learn too many steps",
        7,
        ["learn", o("d.yaml")],
        {"d.yaml": demo_with_steps(MAX_DEMO_STEPS + 1)},
        f"{MAX_DEMO_STEPS + 1} steps; a demonstration has at most {MAX_DEMO_STEPS}",
    ),
    Case(
        "learn YAML too large",
        7,
        ["learn", o("d.yaml")],
        {"d.yaml": "# " + "x" * MAX_YAML_CHARS + "\n"},
        "YAML file too large",
    ),
    Case(
        "learn stacks 4 high",
        7,
        ["learn", o("d.yaml")],
        {"d.yaml": GOOD_DEMO.replace("{G5: [O1, O2, O3]}", "{G5: [O1]}") + demo_steps_tall()},
        "G5 would hold 4 parts; a stack is at most 3 parts high",
    ),
    Case(
        "plan goal 4 high",
        7,
        ["plan", o("g.yaml"), "--demos", *DEMOS],
        {"g.yaml": "task: t\ngoal: {G5: [O1, O2, O3, O4]}\n"},
        "G5 stacks 4 parts",
    ),
    Case(
        "motion plan too long",
        7,
        ["motion", o("p.json"), "-o", o("t.json")],
        {"p.json": plan_json(MAX_PLAN_STEPS + 1)},
        f"a plan has at most {MAX_PLAN_STEPS}",
    ),
    Case(
        "motion --workers 1000",
        7,
        ["motion", o("p.json"), "-o", o("t.json"), "--workers", "1000"],
        {"p.json": plan_json()},
        "--workers must be 1..64",
        names=None,
    ),
    Case(
        "demo --workers 0",
        7,
        ["demo", "--kinematic", "-o", o("out"), "--workers", "0"],
        {},
        "--workers must be 1..64, not 0",
        names=None,
    ),
    Case(
        "run --workers 1000",
        7,
        ["run", STACKING, "--demos", *DEMOS, "-o", o("out"), "--workers", "1000"],
        {},
        "--workers must be 1..64",
        names=None,
    ),
    # 8. partial results: exit 1 writes nothing; inputs are checked before folders appear
    Case(
        "plan -o with no plan",
        8,
        ["plan", SHAPE, "--demos", DEMO1, "-o", o("p.json")],
        {},
        "no process reaches the goal",
        names=None,
        code=1,
    ),
    Case(
        "run with a bad demo",
        8,
        ["run", STACKING, "--demos", o("d.yaml"), "-o", o("new/out"), "--no-progress"],
        {"d.yaml": GOOD_DEMO.replace("to: G5}", "to: G0}", 1)},
        "unknown cell",
    ),
    Case(
        "simulate a task plan",
        8,
        ["simulate", o("p.json"), "-o", o("out")],
        {"p.json": plan_json()},
        "not a TIMED.json",
    ),
    Case(
        "clearance a task plan",
        8,
        ["clearance", o("p.json"), "--json"],
        {"p.json": plan_json()},
        "not a TIMED.json",
    ),
    Case(
        "export a task plan",
        8,
        ["export", o("p.json"), "--rapid", o("rapid")],
        {"p.json": plan_json()},
        "not a TIMED.json",
    ),
    Case(
        "export a plan that failed",
        8,
        ["export", o("t.json"), "--ros2-bag", o("bag")],
        {"t.json": timed_json(lambda d: d.update(ok=False, failure="step 2: no IK"))},
        "did not reach its goal",
    ),
    Case(
        "stream a malformed TIMED.json",
        8,
        ["stream", o("t.json"), "--dry-run"],
        {"t.json": '{"format": '},
        "malformed JSON",
    ),
    Case(
        "stream --egm without a port",
        4,
        ["stream", o("t.json"), "--egm", "localhost"],
        {"t.json": timed_json()},
        "expected HOST:PORT",
        names=None,
    ),
    Case(
        "egm-emulator --start a task plan",
        8,
        ["egm-emulator", "--start", o("p.json"), "--duration", "0.1"],
        {"p.json": plan_json()},
        "not a TIMED.json",
    ),
    # 9. quiet servers: Drake imported and a live Meshcat made, the error is still one line
    Case(
        "simulate --meshcat, stock mismatch",
        9,
        ["simulate", o("t.json"), "--meshcat", "-o", o("out"), "--no-progress"],
        {"t.json": timed_json(lambda d: d.update(initial_stock={"1": "O2"}))},
        "initial_stock differs from the workcell",
    ),
    Case(
        "clearance, stock mismatch",
        9,
        ["clearance", o("t.json")],
        {"t.json": timed_json(lambda d: d.update(initial_stock={"1": "O2"}))},
        "initial_stock differs from the workcell",
    ),
    # 11. public FOON files say what they are
    Case(
        "learn a FOON-111 kitchen file",
        11,
        ["learn", o("f.txt")],
        {"f.txt": FOON111},
        "line 3: not an assembly FOON: object 'mixing bowl' has no grid location",
    ),
    Case(
        "convert a FOON with flour",
        11,
        ["convert", o("f.txt"), o("f.json")],
        {"f.txt": FOON111.replace("S1\tempty", "S1\tcontains\t{flour}")},
        "line 4: not an assembly FOON: object 'mixing bowl' holds 'flour'",
    ),
]


def _make(folder: Path, files: dict[str, object]) -> None:
    for name, content in files.items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if content is FIFO:
            os.mkfifo(path)
        elif content is FOLDER:
            path.mkdir()
        elif isinstance(content, Link):
            path.symlink_to(content.target)
        elif isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(str(content), encoding="utf-8")


def snapshot(folder: Path) -> dict[str, tuple]:
    """Every entry below ``folder``: type and content (or link target)."""
    seen = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = Path(root) / name
            info = path.lstat()
            if stat.S_ISLNK(info.st_mode):
                seen[str(path)] = ("link", os.readlink(path))
            elif stat.S_ISREG(info.st_mode):
                digest = hashlib.sha256(path.read_bytes()).hexdigest()
                seen[str(path)] = ("file", digest, stat.S_IMODE(info.st_mode))
            else:
                seen[str(path)] = (stat.S_IFMT(info.st_mode),)
    return seen


def test_every_command_and_class_is_covered():
    from foon_drake.cli import build_parser

    commands = set(build_parser()._subparsers._group_actions[0].choices)
    assert commands == {c.argv[0] for c in CASES}
    assert {c.cls for c in CASES} >= {1, 2, 3, 4, 5, 6, 7, 8, 9, 11}  # 10: tests below


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case: Case, tmp_path: Path, capfd):
    _make(tmp_path, case.files)
    before = snapshot(tmp_path)
    argv = [a.replace("{d}", str(tmp_path)) for a in case.argv]
    code = main(argv)
    err = capfd.readouterr().err
    lines = err.strip().splitlines()
    assert code == case.code, err
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert case.says in lines[0], lines[0]
    if case.names is not None:
        assert case.names.replace("{d}", str(tmp_path)) in lines[0], lines[0]
    assert snapshot(tmp_path) == before


# -- 10. deterministic output ----------------------------------------------------------------


def test_plan_output_is_byte_identical_between_runs(tmp_path, capfd):
    for name in ("a.json", "b.json"):
        assert main(["plan", STACKING, "--demos", *DEMOS, "-o", str(tmp_path / name)]) == 0
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()
    assert "seconds" not in json.loads((tmp_path / "a.json").read_text(encoding="utf-8"))
    assert " ms" in capfd.readouterr().out  # the timing is printed, not written


# -- output paths: FIFO, symlink, read-only folder -------------------------------------------


def _plan(out: str) -> int:
    return main(["plan", STACKING, "--demos", *DEMOS, "-o", out])


@pytest.mark.parametrize("command", ["learn", "convert", "show", "plan"])
def test_o_onto_a_fifo_leaves_it_a_fifo(command, tmp_path, capfd):
    fifo = tmp_path / ("out.svg" if command == "show" else "out.json")
    os.mkfifo(fifo)
    argv = {
        "learn": ["learn", DEMO1, "-o", str(fifo)],
        "convert": ["convert", DEMO1, str(fifo)],
        "show": ["show", DEMO1, "-o", str(fifo)],
        "plan": ["plan", STACKING, "--demos", *DEMOS, "-o", str(fifo)],
    }[command]
    assert main(argv) == 2
    assert "is a FIFO" in capfd.readouterr().err
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == [fifo.name]


def test_o_onto_a_symlink_writes_through_and_keeps_the_link(tmp_path):
    target = tmp_path / "real" / "plan.json"
    target.parent.mkdir()
    target.write_text("old", encoding="utf-8")
    target.chmod(0o640)
    link = tmp_path / "plan.json"
    link.symlink_to(target)
    assert _plan(str(link)) == 0
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert json.loads(target.read_text(encoding="utf-8"))["task"] == "stacking"
    assert stat.S_IMODE(target.stat().st_mode) == 0o640  # a replaced file keeps its mode
    assert sorted(p.name for p in target.parent.iterdir()) == ["plan.json"]  # no temp left


def test_o_onto_a_dangling_symlink_creates_its_target(tmp_path):
    link = tmp_path / "plan.json"
    link.symlink_to(tmp_path / "made.json")
    assert _plan(str(link)) == 0
    assert link.is_symlink() and (tmp_path / "made.json").is_file()


def test_output_folder_symlink_is_written_through(tmp_path, capfd):
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "out").symlink_to(real)
    assert main(["reproduce", "-o", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out").is_symlink()
    assert {"tables.txt", "reproduce.json"} <= {p.name for p in real.iterdir()}
    assert not [p for p in real.iterdir() if p.name.startswith(".")]


def test_o_into_a_read_only_folder_is_refused_and_leaves_it(tmp_path, capfd):
    """Refused for a user (the kernel says no) and for root (the folder's mode says no)."""
    folder = tmp_path / "ro"
    folder.mkdir()
    (folder / "old.json").write_text("old", encoding="utf-8")
    folder.chmod(0o555)
    try:
        assert _plan(str(folder / "plan.json")) == 2
        err = capfd.readouterr().err
        assert "cannot write in" in err
        assert "Permission denied" in err or "a read-only folder (dr-xr-xr-x)" in err
        assert [p.name for p in folder.iterdir()] == ["old.json"]
        assert (folder / "old.json").read_text(encoding="utf-8") == "old"
        assert main(["reproduce", "-o", str(folder / "sub")]) == 2
        assert [p.name for p in folder.iterdir()] == ["old.json"]
    finally:
        folder.chmod(0o755)


def test_o_into_a_folder_that_takes_no_files_is_refused_even_as_root(capfd):
    """/proc/self refuses new files to everyone, root included: the same probe that refuses
    a read-only folder to a user refuses it before any work."""
    before = sorted(os.listdir("/proc/self"))
    assert _plan("/proc/self/plan.json") == 2
    assert "cannot write in /proc/" in capfd.readouterr().err
    assert "plan.json" not in os.listdir("/proc/self") and len(before) > 0


def test_failed_final_write_keeps_the_result_and_says_where(tmp_path, monkeypatch):
    from foon_drake.errors import OutputError
    from foon_drake.outputs import write_output

    def broken(path, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("foon_drake.outputs.write_bytes_atomic", broken)
    with pytest.raises(OutputError) as info:
        write_output(tmp_path / "TIMED.json", "finished work", keep=True)
    message = str(info.value)
    assert "No space left on device" in message and "the result is kept in " in message
    kept = Path(message.rsplit("the result is kept in ", 1)[1])
    try:
        assert kept.read_text(encoding="utf-8") == "finished work"
    finally:
        kept.unlink()
    assert not (tmp_path / "TIMED.json").exists()


def test_docs_list_every_size_limit_with_its_value():
    import foon_drake.limits as limits

    rows = {
        line.split("|")[1].strip(" `"): line
        for line in (REPO / "docs" / "inputs.md").read_text(encoding="utf-8").splitlines()
        if line.startswith("| `MAX_")
    }
    names = [n for n in dir(limits) if n.startswith("MAX_")]
    assert sorted(rows) == sorted(names)
    for name in names:
        assert f"| {getattr(limits, name)} " in rows[name], rows[name]


def test_staged_folder_leaves_nothing_on_failure_and_everything_on_success(tmp_path):
    from foon_drake.outputs import staged_dir

    out = tmp_path / "new" / "out"
    with pytest.raises(RuntimeError), staged_dir(out) as stage:
        (stage / "stacking.html").write_text("half", encoding="utf-8")
        raise RuntimeError("interrupted half-way")
    assert not (tmp_path / "new").exists()  # the folders it made are gone again
    with staged_dir(out) as stage:
        for name in ("report.json", "a.png", "report.md"):
            (stage / name).write_text(name, encoding="utf-8")
    assert sorted(p.name for p in out.iterdir()) == ["a.png", "report.json", "report.md"]


def test_foon_files_have_their_own_size_limit(tmp_path):
    """Every input is capped; FOON files by MAX_FOON_BYTES (a 100,000-unit FOON is ~90 MB,
    over the 64 MiB of the other inputs)."""
    from foon_drake.errors import InputError
    from foon_drake.limits import MAX_FOON_BYTES, MAX_INPUT_BYTES
    from foon_drake.readers import read_text

    path = tmp_path / "big.json"
    path.write_text("x" * 100, encoding="utf-8")
    with pytest.raises(InputError, match="too large"):
        read_text(path, "FOON file", limit=50)
    assert read_text(path, "FOON file", limit=100) == "x" * 100
    assert MAX_FOON_BYTES > 90 * 2**20 > MAX_INPUT_BYTES
