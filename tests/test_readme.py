"""The README and docs/ match the code: every command and option of --help is documented, links resolve."""

import re

import click

from ftlog.cli import app

from .conftest import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
README = "\n".join(p.read_text() for p in PAGES)  # the README and its pages, read as one document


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
    commands = re.findall(r"^make (\w+)", (ROOT / "README.md").read_text(), flags=re.MULTILINE)
    assert commands[:2] == ["demo", "test"]
    for target in commands:
        assert re.search(rf"^{target}:", makefile, flags=re.MULTILINE), target


def test_ci_runs_the_readme_test_command():
    assert "make test" in (ROOT / ".ci" / "run").read_text()


def test_the_reader_options_table_is_made_from_the_declarations():
    from ftlog.converters.options import READER_OPTIONS, table
    from ftlog.converters.registry import applies_to

    start = README.index("| option | applies to |", README.index("Options that say how to read an input"))
    shown = README[start : README.index("\n\n", start)]
    assert shown == table(applies_to())  # flags, where each applies and meanings: regenerate with table()
    assert re.findall(r"^\| `(--[\w-]+)", shown, flags=re.MULTILINE) == [o.flag for o in READER_OPTIONS]
    assert "| `--split-gap SECONDS` | bags and MCAP, echo dumps |" in shown


def _slug(heading: str) -> str:
    """Return GitHub's anchor of a heading."""
    return re.sub(r"[^\w\- ]", "", heading.lstrip("#").strip().lower()).replace(" ", "-")


def test_every_page_is_linked_and_every_link_resolves():
    readme = (ROOT / "README.md").read_text()
    for page in PAGES[1:]:
        assert f"docs/{page.name}" in readme, page.name  # reachable from the README
    assert len(readme.splitlines()) <= 260  # what it is, the two commands, a tour, the guarantees, links
    for page in PAGES:
        for target, anchor in re.findall(r"\]\(([^)#\s]*)(?:#([\w\-]+))?\)", page.read_text()):
            if target.startswith(("http://", "https://")):
                continue
            linked = (page.parent / target).resolve() if target else page
            assert linked.exists(), f"{page.name}: {target}"
            if anchor and linked.suffix == ".md":
                headings = [_slug(h) for h in re.findall(r"^#+ .*$", linked.read_text(), flags=re.MULTILINE)]
                assert anchor in headings, f"{page.name}: {target}#{anchor}"
