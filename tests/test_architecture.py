"""The package's shape, checked from the source: layers import only downwards, no import
cycles, no module reaches into another's private names or mutates another's state."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

PACKAGE = Path(__file__).resolve().parents[1] / "foon_drake"
# A layer may import itself and the layers listed after it, never those before it
# (README, "Layout"): measuring weights reads the motion and execution levels and writes back
# to the task level; the TIMED.json contract sits between motion (writes) and execute (reads).
LAYERS = ("measure", "execute", "motion", "timed", "camera", "perceive", "workcell", "foon")
# The motion level's rooms in pipeline order: a room imports itself, the rooms before it and
# the motion level's shared modules (settings, failure kinds, limits, bounds: ROOM None).
MOTION_ROOMS = ("candidates", "segment", "choice", "continuous", "schedule")
MOTION_TOP = {"planner", "planning", "dual_planner", "commands"}  # above every room
TOP_LEVEL = {"cli", "__main__"}  # wire the layers together


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
TREES = {name: ast.parse(path.read_text(encoding="utf-8")) for name, path in MODULES.items()}


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.Module, module_level_only: bool):
    """(imported module, names, node) for every runtime import (TYPE_CHECKING blocks left out)."""
    out: list = []

    def visit(node: ast.AST, top: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                continue
            if (
                isinstance(child, ast.ImportFrom)
                and child.module
                and (top or not module_level_only)
            ):
                out.append((child.module, [a.name for a in child.names], child))
            elif isinstance(child, ast.Import) and (top or not module_level_only):
                out.extend((a.name, [], child) for a in child.names)
            inner = top and not isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef)
            visit(child, inner)

    visit(tree, True)
    return out


def _graph(module_level_only: bool) -> nx.DiGraph:
    g = nx.DiGraph()
    g.add_nodes_from(MODULES)
    for name, tree in TREES.items():
        for target, names, _node in _imports(tree, module_level_only):
            for candidate in [target] + [f"{target}.{n}" for n in names]:
                if candidate in MODULES and candidate != name:
                    g.add_edge(name, candidate)
    return g


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def test_no_import_cycles() -> None:
    for module_level_only in (True, False):
        cycles = list(nx.simple_cycles(_graph(module_level_only)))
        assert not cycles, f"import cycles (module level only: {module_level_only}): {cycles}"


def test_layers_import_only_downwards() -> None:
    bad = []
    for a, b in _graph(module_level_only=False).edges:
        la, lb = _layer(a), _layer(b)
        if la and lb and LAYERS.index(lb) < LAYERS.index(la):
            bad.append(f"{a} -> {b}")
        if la and b.split(".")[-1] in TOP_LEVEL:
            bad.append(f"{a} -> {b}")
    assert not bad, bad


def _room(module: str) -> int | None:
    """Index of a motion module's place: its room, or len(MOTION_ROOMS) for the planner."""
    parts = module.split(".")
    if parts[:2] != ["foon_drake", "motion"] or len(parts) < 3:
        return None
    if parts[2] in MOTION_ROOMS:
        return MOTION_ROOMS.index(parts[2])
    return len(MOTION_ROOMS) if parts[2] in MOTION_TOP else -1


def test_motion_rooms_import_only_earlier_rooms() -> None:
    bad = [
        f"{a} -> {b}"
        for a, b in _graph(module_level_only=False).edges
        if _room(a) is not None and _room(b) is not None and _room(b) > _room(a)
    ]
    assert not bad, bad


def test_every_motion_module_has_a_room() -> None:
    shared = {m for m in MODULES if _room(m) == -1 and m.count(".") == 2}
    assert shared == {
        "foon_drake.motion.bounds",
        "foon_drake.motion.config",
        "foon_drake.motion.failure",
        "foon_drake.motion.limits",
        "foon_drake.motion.stage_clock",
    }, shared


def test_no_private_names_of_other_modules() -> None:
    bad = []
    for name, tree in TREES.items():
        imported_modules = {}
        for target, names, node in _imports(tree, module_level_only=False):
            if target.startswith("foon_drake") and target != name:
                bad += [f"{name}: from {target} import {n}" for n in names if _private(n)]
                if isinstance(node, ast.Import):
                    imported_modules[target.split(".")[-1]] = target
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id in imported_modules
                and _private(node.attr)
            ):
                bad.append(f"{name}: {node.value.id}.{node.attr}")
    assert not bad, bad


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


# Python's own hooks, documented to be assigned (foon_drake.interrupts sets one for the
# length of a command and restores it).
INTERPRETER_HOOKS = {"sys.unraisablehook"}


def test_no_module_mutates_another_modules_state() -> None:
    """No assignment to another module's attribute, no ``global`` of an imported name, and no
    function that rebinds globals is called while a module is imported."""
    bad = []
    for name, tree in TREES.items():
        imported = set()
        for _target, names, node in _imports(tree, module_level_only=False):
            imported |= {a.asname or a.name.split(".")[0] for a in node.names}
            del names
        rebinding = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                for inner in ast.walk(node):
                    if isinstance(inner, ast.Global):
                        rebinding.add(node.name)
                        bad += [
                            f"{name}: global {g} (imported)" for g in inner.names if g in imported
                        ]
            if isinstance(node, ast.Assign | ast.AugAssign | ast.AnnAssign):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                for t in targets:
                    if (
                        isinstance(t, ast.Attribute)
                        and isinstance(t.value, ast.Name)
                        and t.value.id in imported
                        and f"{t.value.id}.{t.attr}" not in INTERPRETER_HOOKS
                    ):
                        bad.append(f"{name}: assigns {t.value.id}.{t.attr}")
        for stmt in tree.body:
            calls = [n for n in ast.walk(stmt) if isinstance(n, ast.Call)]
            if isinstance(stmt, ast.FunctionDef | ast.ClassDef):
                continue
            for call in calls:
                if isinstance(call.func, ast.Name) and call.func.id in rebinding:
                    bad.append(f"{name}: calls {call.func.id}() at import")
    assert not bad, bad


def test_dunder_all_is_at_the_top() -> None:
    for name, tree in TREES.items():
        for i, stmt in enumerate(tree.body):
            if isinstance(stmt, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "__all__" for t in stmt.targets
            ):
                before = [s for s in tree.body[:i] if not _dunder_assignment(s)]
                assert all(isinstance(s, ast.Import | ast.ImportFrom | ast.Expr) for s in before), (
                    f"{name}: __all__ after code (line {stmt.lineno})"
                )


def _dunder_assignment(stmt: ast.stmt) -> bool:
    return isinstance(stmt, ast.Assign) and all(
        isinstance(t, ast.Name) and t.id.startswith("__") for t in stmt.targets
    )


MAX_FILE_LINES = 500
MAX_FUNCTION_LINES = 80


def _sizes() -> tuple[dict[str, int], dict[str, int]]:
    """Lines of every file of foon_drake, and of every function (by file and name)."""
    files, functions = {}, {}
    root = PACKAGE.parent
    for name, tree in TREES.items():
        rel = MODULES[name].relative_to(root).as_posix()
        files[rel] = len(MODULES[name].read_text(encoding="utf-8").splitlines())
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                key = f"{rel}:{node.name}"
                functions[key] = max(functions.get(key, 0), node.end_lineno - node.lineno + 1)
    return files, functions


def test_no_file_over_500_lines() -> None:
    files, _ = _sizes()
    bad = {k: n for k, n in files.items() if n > MAX_FILE_LINES}
    assert not bad, f"split these (at most {MAX_FILE_LINES} lines a file): {bad}"


def test_no_function_over_80_lines() -> None:
    _, functions = _sizes()
    bad = {k: n for k, n in functions.items() if n > MAX_FUNCTION_LINES}
    assert not bad, f"split these (at most {MAX_FUNCTION_LINES} lines a function): {bad}"


# The loaders of the files under plans/ (docs/inputs.md, "Settings files"), each defined in
# the module named; besides it only the commands (cli, options, */commands) call them:
# settings are loaded at the command and passed down (issue 23).
SETTINGS_LOADERS = {
    "load_layout": "foon_drake.workcell.layout",
    "load_taught": "foon_drake.motion.candidates.taught",
    "load_motion_config": "foon_drake.motion.config",
    "load_sim_config": "foon_drake.execute.config",
    "load_camera_settings": "foon_drake.perceive.calibration",
    "load_randomisation": "foon_drake.measure.randomisation",
    "load_settings": "foon_drake.settings",
    "load_robot_config": "foon_drake.robot.config",
}


def _is_command_module(name: str) -> bool:
    return name in {"foon_drake.cli", "foon_drake.options"} or name.endswith(".commands")


def test_settings_are_loaded_only_by_the_commands() -> None:
    calls = []
    for name, tree in TREES.items():
        for node in ast.walk(tree):
            if not isinstance(node, ast.Call):
                continue
            f = node.func
            called = (
                f.id
                if isinstance(f, ast.Name)
                else f.attr
                if isinstance(f, ast.Attribute)
                else None
            )
            if called in SETTINGS_LOADERS and not _is_command_module(name):
                calls.append((name, called, node.lineno))
    # a settings module's own load_* reads its file with load_settings: allowed
    bad = [
        (m, c, line)
        for m, c, line in calls
        if not (c == "load_settings" and m in SETTINGS_LOADERS.values())
    ]
    assert not bad, f"settings loaded below the commands (pass them down): {bad}"
    assert calls, "the check found no loader call at all: it would pass for nothing"
