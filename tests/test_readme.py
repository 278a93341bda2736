"""The README matches the code: every command and option of --help is documented, the two commands exist."""

import re

import click

from ftlog.cli import app

from .conftest import ROOT

README = (ROOT / "README.md").read_text()


def test_every_command_and_option_is_documented():
    assert isinstance(app, click.Group)
    for name, command in app.commands.items():
        assert f"ftlog {name}" in README, name
        for param in command.params:
            if isinstance(param, click.Option):
                longest = max(param.opts, key=len)
                assert re.search(rf"(?<![\w-]){re.escape(longest)}(?![\w-])", README), f"{name} {longest}"
    for param in app.params:
        assert max(param.opts, key=len) in README


def test_the_two_commands_are_make_targets():
    makefile = (ROOT / "Makefile").read_text()
    commands = re.findall(r"^make (\w+)", README, flags=re.MULTILINE)
    assert commands[:2] == ["demo", "test"]
    for target in commands:
        assert re.search(rf"^{target}:", makefile, flags=re.MULTILINE), target


def test_ci_runs_the_readme_test_command():
    assert "make test" in (ROOT / ".ci" / "run").read_text()


def test_the_reader_options_table_is_the_declarations():
    from ftlog.options import READER_OPTIONS

    rows = re.findall(r"^\| `(--[\w-]+)", README, flags=re.MULTILINE)
    declared = [o.flag for o in READER_OPTIONS]
    assert [r for r in rows if r in declared] == declared  # every one, in the declared order
    start = README.index("Options that say how to read an input")
    table = README[start : README.index("\n\n", README.index("| option |", start))]
    assert re.findall(r"^\| `(--[\w-]+)", table, flags=re.MULTILINE) == declared
