"""The examples/ notebook runs headless from top to bottom, and ftlog.show embeds the viewer offline."""

from __future__ import annotations

import json
import re
from pathlib import Path

import nbclient
import nbformat
import pytest

from ..conftest import ROOT

pytestmark = pytest.mark.slow  # a kernel, a small simulated grid and a classifier: ~20 s

PROBE = """
import rerun_notebook, json
print(json.dumps({"inline": not str(rerun_notebook.ESM_MOD).startswith("http"),
                  "size": len(str(rerun_notebook.ESM_MOD)), "left": work.exists()}))
"""


def test_the_tour_runs_and_shows_its_viewers_offline(tmp_path: Path) -> None:
    notebook = nbformat.read(ROOT / "examples" / "tour.ipynb", as_version=4)
    notebook.cells.append(nbformat.v4.new_code_cell(PROBE))
    client = nbclient.NotebookClient(notebook, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})  # fmt: skip
    client.execute()  # raises CellExecutionError on the first cell that fails
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    widgets = [o for o in outputs if "application/vnd.jupyter.widget-view+json" in o.get("data", {})]
    assert len(widgets) == 3  # the segmented trial, a trial with its prediction, the overview
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "10 trials from 10 inputs, 0 failed" in text
    assert "25 trials" in text
    # the trial shown with its prediction is a push beside the hole (was the first grid trial, its peg
    # rattling at the centre): a move label, and the grid's farthest offset (3 mm on both axes)
    assert re.search(r"labelled '(move (up|down|left|right))' 4\.2 mm from the centre", text), text
    probe = json.loads(text.strip().splitlines()[-1])
    assert probe["inline"]  # the viewer's files are in the notebook, not fetched from the internet
    assert probe["size"] > 1_000_000  # the viewer's JS and Wasm
    assert not probe["left"]  # the tour's scratch folder is gone (each run left one in /tmp)


def test_show_refuses_what_it_cannot_show_in_one_line() -> None:
    import ftlog
    from ftlog.errors import OptionsError
    from ftlog.sim.synthetic import make_trial
    from ftlog.view.notebook import MOST_SHOWN

    many = [make_trial(seed=k, duration=0.5) for k in range(MOST_SHOWN + 1)]
    with pytest.raises(OptionsError, match='blueprint="overview"'):
        ftlog.show(many)
    with pytest.raises(
        OptionsError, match="unknown view 'side-by-side'; choose one of trial, overview, compare, sim"
    ):
        ftlog.show(many[0], blueprint="side-by-side")  # the views of ftlog.view.views, as ftlog view offers
    with pytest.raises(OptionsError, match="not int"):
        ftlog.show(3)


def test_show_refuses_a_widget_of_another_rerun_release_in_one_line() -> None:
    from importlib.metadata import version

    from ftlog.errors import OptionsError
    from ftlog.view.notebook import check_versions

    check_versions(version("rerun-sdk"))  # the same release: nothing to say
    with pytest.raises(OptionsError, match=r"rerun-notebook 0\.40\.0 cannot show the data of rerun-sdk"):
        check_versions("0.40.0")
