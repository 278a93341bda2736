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
