"""The registry of analyses (:mod:`drumflow.registry`) and what is derived from it.

Every entry must name things that exist: its command is a ``click`` command, its stage and
measurement modules import. The command line is built from it (:func:`drumflow.cli.make_cli`):
a toy analysis registered by one line gets its command, and its stage and measurement are
listed where ``reproduce`` and ``drumflow sweep -m`` look for them. The stage protocol and
the measurement protocol have their own recipe tests: ``tests/report/test_stages.py`` and
``tests/test_sweep_registry.py``. The how-to is ``docs/howto/adding-an-analysis.md``.
"""

from __future__ import annotations

import sys
import types

import click
import pytest
from click.testing import CliRunner

from drumflow import registry
from drumflow.cli import TOOLS, cli, make_cli
from drumflow.registry import ANALYSES, Analysis


def test_every_entry_names_what_exists():
    names = [a.name for a in ANALYSES]
    assert len(set(names)) == len(names)
    for a in ANALYSES:
        assert a.name.isidentifier() and a.name == a.name.lower(), a.name
        if a.command:
            assert isinstance(registry.resolve(a.command), click.Command), a.command
        for path in (*a.stages, *a.measurements):
            assert isinstance(registry.resolve(path), types.ModuleType), path
    stages = registry.stages()
    assert len(set(stages)) == len(stages)
    measurements = registry.measurement_names()
    assert len(set(measurements)) == len(measurements)


def test_the_command_line_is_the_tools_and_the_registered_commands():
    expected = {registry.resolve(p).name for p in (*TOOLS, *registry.commands())}
    assert set(cli.commands) == expected
    for path in registry.commands():  # the very command objects, not copies
        command = registry.resolve(path)
        assert cli.commands[command.name] is command
    help_text = CliRunner().invoke(cli, ["--help"]).output
    for name in expected:
        assert f"  {name} " in help_text, name


@pytest.fixture
def toy(monkeypatch):
    """A toy analysis in a module of its own, registered by one line (here: a monkeypatched registry)."""
    mod = types.ModuleType("toy_analysis")

    @click.command("toy", short_help="A toy: theta_r / theta_m of the model.")
    @click.option("--alpha", type=float, default=1.0, show_default=True)
    def toy_cmd(alpha):
        from drumflow import DrumModel

        m = DrumModel(alpha=alpha)
        click.echo(f"{m.theta_r / m.theta_m:.6f}")

    mod.toy_cmd = toy_cmd
    monkeypatch.setitem(sys.modules, mod.__name__, mod)
    entry = Analysis("toy", command="toy_analysis:toy_cmd", stages=("toy_analysis",), measurements=("toy_analysis",))
    monkeypatch.setattr(registry, "ANALYSES", (*ANALYSES, entry))  # the one registration line
    return mod


def test_a_registered_toy_gets_its_command_stage_and_measurement(toy):
    from drumflow import DrumModel

    group = make_cli()
    assert group.commands["toy"] is toy.toy_cmd
    result = CliRunner().invoke(group, ["toy", "--alpha", "0.8"])
    m = DrumModel(alpha=0.8)
    assert result.exit_code == 0 and result.output.strip() == f"{m.theta_r / m.theta_m:.6f}"
    assert "toy" in CliRunner().invoke(group, ["--help"]).output
    # reproduce runs the stages in registry order: the toy's last
    assert registry.stages()[-1] == "toy_analysis"
    # drumflow sweep -m lists the module's last name, without importing it
    assert registry.measurement_names()[-1] == "toy_analysis"
    # the command line built at import is left as it was
    assert "toy" not in cli.commands


def test_registry_strings_resolve_and_fail_clearly():
    assert registry.resolve("drumflow.registry:ANALYSES") is registry.ANALYSES
    assert registry.resolve("drumflow.registry") is registry
    with pytest.raises(ModuleNotFoundError):
        registry.resolve("drumflow.no_such_module:x")
    with pytest.raises(AttributeError):
        registry.resolve("drumflow.registry:no_such_name")
    with pytest.raises(TypeError):
        Analysis("toy", "a summary")  # the fields after the name are given by name
