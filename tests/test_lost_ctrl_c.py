"""A Ctrl-C whose KeyboardInterrupt Python swallows still stops the command: exit 130,
nothing written. CI once saw it lost inside logging's at-fork hook while a worker process
started ("Exception ignored in: <function _releaseLock ...>"), and the demo ran on to exit 0;
a ``__del__`` swallows exceptions the same way, so the tests press Ctrl-C inside one."""

from __future__ import annotations

import os
import signal

import pytest

from foon_drake.cli import main
from foon_drake.interrupts import interrupted, raise_if_interrupted, remembering_interrupts
from foon_drake.paths import plans_dir

PLANS = plans_dir()
DEMOS = [str(p) for p in sorted((PLANS / "demos").glob("*.yaml"))]


class _PressesCtrlCWhenCollected:
    def __del__(self) -> None:
        os.kill(os.getpid(), signal.SIGINT)


def _lose_a_ctrl_c() -> None:
    """Press Ctrl-C where its exception is swallowed (printed as 'Exception ignored')."""
    _PressesCtrlCWhenCollected()  # collected at once: __del__ runs, the exception is ignored


def test_a_swallowed_ctrl_c_is_remembered():
    with remembering_interrupts():
        _lose_a_ctrl_c()
        assert interrupted()
        with pytest.raises(KeyboardInterrupt):
            raise_if_interrupted()
    with remembering_interrupts():
        assert not interrupted()  # each command starts afresh


def test_plan_with_a_lost_ctrl_c_exits_130_and_writes_nothing(tmp_path, monkeypatch, capsys):
    import foon_drake.foon.commands as commands

    real = commands.write_output

    def write_after_ctrl_c(*args, **kwargs):
        _lose_a_ctrl_c()
        return real(*args, **kwargs)

    monkeypatch.setattr(commands, "write_output", write_after_ctrl_c)
    out = tmp_path / "plan.json"
    goal = str(PLANS / "tasks" / "stacking.yaml")
    assert main(["plan", goal, "--demos", *DEMOS, "-o", str(out)]) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines() == ["foon-drake: interrupted"]  # no "Exception ignored"
    assert list(tmp_path.iterdir()) == []


def test_reproduce_with_a_lost_ctrl_c_leaves_no_folder(tmp_path, monkeypatch, capsys):
    import foon_drake.foon.experiment as experiment

    real = experiment.format_tables

    def tables_after_ctrl_c(rep):
        _lose_a_ctrl_c()
        return real(rep)

    monkeypatch.setattr(experiment, "format_tables", tables_after_ctrl_c)
    out = tmp_path / "new" / "out"
    assert main(["reproduce", "-o", str(out)]) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines() == ["foon-drake: interrupted"]
    assert not (tmp_path / "new").exists()


def test_an_interrupt_turned_into_another_error_is_an_interrupt(tmp_path, monkeypatch, capsys):
    """Ctrl-C while pybind11 converts arguments comes back as a TypeError ("incompatible
    constructor arguments", seen in CI while a scene was built): exit 130, no traceback."""
    import foon_drake.foon.commands as commands

    def write_after_ctrl_c(*args, **kwargs):
        _lose_a_ctrl_c()
        raise TypeError("__init__(): incompatible constructor arguments")

    monkeypatch.setattr(commands, "write_output", write_after_ctrl_c)
    goal = str(PLANS / "tasks" / "stacking.yaml")
    out = tmp_path / "plan.json"
    assert main(["plan", goal, "--demos", *DEMOS, "-o", str(out)]) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines() == ["foon-drake: interrupted"]
    assert list(tmp_path.iterdir()) == []


def test_other_errors_are_not_hidden(tmp_path, monkeypatch):
    import foon_drake.foon.commands as commands

    def broken(*args, **kwargs):
        raise TypeError("a real bug")

    monkeypatch.setattr(commands, "write_output", broken)
    goal = str(PLANS / "tasks" / "stacking.yaml")
    with pytest.raises(TypeError, match="a real bug"):
        main(["plan", goal, "--demos", *DEMOS, "-o", str(tmp_path / "plan.json")])
