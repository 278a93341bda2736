"""The view registry (view.views): the choices of `ftlog view` and `ftlog.show`, and their recordings."""

from __future__ import annotations

from pathlib import Path

import pytest
from rerun.chunk import RrdReader

from ftlog.cli import main
from ftlog.errors import OptionsError
from ftlog.sim.synthetic import make_trial
from ftlog.view.entities import trial_application
from ftlog.view.views import OFFERED, VIEWS, view_of

from ..conftest import ROOT


def test_the_command_line_offers_what_the_registry_does(cli) -> None:
    shown = cli("view", "--help")
    assert f"[{'|'.join(OFFERED)}]" in shown.out.replace("\n", "").replace(" ", "")
    said = " ".join(shown.out.split())  # --help wraps its lines
    for name in OFFERED:
        assert f"{name}, {VIEWS[name].help}" in said, name
    with pytest.raises(OptionsError, match="unknown view 'policy'"):
        view_of("policy")  # a layout of episodes, not a view of trials


@pytest.mark.parametrize("name", OFFERED)
def test_each_view_makes_its_recordings(tmp_path: Path, name: str) -> None:
    trials = [make_trial(shape_sides=k, offset=(0.0015 * k, 0.0, 0.0), seed=k) for k in (3, 4)]
    view = VIEWS[name]
    path = view.save_all(trials, tmp_path / f"{name}.rrd")
    reader = RrdReader(path)
    made = sorted((r.application_id, r.recording_id) for r in reader.recordings())
    if view.whole:  # one recording comparing both
        assert made == [(view.application, name)]
    else:  # one recording a trial, each with its own id, under its own application (its own layout)
        assert made == sorted((trial_application(t.meta.id), t.meta.id) for t in trials)
    assert len(reader.blueprints()) == (1 if view.whole else 2)  # each recording with its layout
    columns = reader.stream().collect().reader(index="time").to_pandas().columns
    assert any(str(c).startswith(f"/{name}/" if view.whole else "/ft/force") for c in columns), columns
    layout = tmp_path / f"{name}.rbl"
    assert main(["view", str(path), "--blueprint", name, "--save-blueprint", str(layout)]) == 0
    assert layout.stat().st_size > 0


def test_the_readme_says_how_to_add_a_view() -> None:
    readme = (ROOT / "README.md").read_text()
    assert "## Adding a view" in readme
    assert "ftlog/view/views.py" in readme
