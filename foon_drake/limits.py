"""Every size limit on foon-drake's inputs, in one place (docs/inputs.md lists them).

Inputs beyond these are refused early with a one-line :class:`~foon_drake.errors.InputError`
naming the file, before any work whose cost grows with them. The numbers are far above
anything the paper's experiment or the benchmarks use, and far below what would exhaust a
workstation.
"""

from __future__ import annotations

# Bytes and nesting (foon_drake.readers): every input file.
MAX_INPUT_BYTES = 64 * 1024 * 1024  # the largest shipped input is under 1 MiB
MAX_FOON_BYTES = 1024 * 1024 * 1024  # FOON files (.json, .txt): 100,000 units are ~90 MB
MAX_YAML_CHARS = 4 * 1024 * 1024  # YAML (demos, goals, tables, settings) parses slowly
MAX_DEPTH = 64  # nesting of mappings / lists; every format of ours needs fewer than 8
MAX_INT_DIGITS = 30  # no count, index or level of ours comes near 10^30

# Heights: the workcell stacks blocks at levels 1-3 (foon_drake.workcell.layout.MAX_LEVEL);
# a demonstration, goal or plan that stacks higher cannot be built by the robot.
MAX_STACK_HEIGHT = 3

# Task level.
MAX_DEMO_STEPS = 1000  # steps of one demonstration (the paper's have 4-6)
MAX_FOON_UNITS = 1_000_000  # functional units of one FOON file (benchmarks go to 100,000)
MAX_WEIGHT_ENTRIES = 10_000  # overrides, and per-unit entries, of one weight table

# Motion and execution.
MAX_PLAN_STEPS = 100  # steps of a plan given to `motion` (about 2 s of planning each)
MAX_TIMED_DURATION = 600.0  # s of robot motion in a TIMED.json (the paper's plans: 10-13 s)
MAX_TIMED_SAMPLES = 200_000  # trajectory samples in a TIMED.json (100 Hz: 2000 s)
MAX_WORKERS = 64  # --workers
MAX_STOCK_SLOTS = 100  # stock slots of a layout (its overlap check is quadratic); 12 shipped
