"""`ftlog label`, `train`, `predict` and `experiment paper` on a small simulated protocol dataset."""

from __future__ import annotations

import math

import pandas as pd
import pytest
from rerun.chunk import RrdReader

import ftlog
from ftlog.analysis.labels import T1_CLASSES
from ftlog.sim import Protocol
from ftlog.sim.grid import grid, run_grid
from ftlog.store.dataset import Dataset

pytestmark = pytest.mark.slow  # the training commands: run by make test and .ci/run, not make test-fast


@pytest.fixture(scope="module")
def protocol_dataset(tmp_path_factory):
    """Every shape at 3 mm offsets and three angles: 5 x 9 x 3 = 135 trials of 10.1 s."""
    out = tmp_path_factory.mktemp("grid") / "ds"
    points = grid(angles=(math.radians(-3), 0.0, math.radians(3)), step=0.003, limit=0.003)
    run_grid(points, out, protocol=Protocol(duration=10.1), jobs=2)
    return out


def test_label_train_predict(cli, protocol_dataset, tmp_path):
    run = cli("label", protocol_dataset)
    assert run.code == 0, run.err
    assert "shape: 200 27, 3 27, 4 27, 5 27, 6 27" in run.out
    ds = Dataset(protocol_dataset)
    labels = {i: ds[i].meta.labels for i in ds.ids()}

    def of(prefix: str) -> dict[str, str]:
        (found,) = [v for k, v in labels.items() if k.startswith(prefix)]
        return found

    for n in (3, 4, 5, 6):  # every n-gon, whatever its symmetry, at -3, 0 and +3 degrees
        assert of(f"sim-n{n}-x+3.0-y+0.0-a+3-") == {"t1": "move left", "t2": "rotate right", "shape": str(n)}
        assert of(f"sim-n{n}-x-3.0-y+3.0-a-3-")["t1"] == "move right"  # a diagonal: x wins
        assert of(f"sim-n{n}-x+0.0-y+3.0-a-3-")["t2"] == "rotate left"
        assert of(f"sim-n{n}-x+0.0-y-3.0-a+0-") == {"t1": "move up", "t2": "don't rotate", "shape": str(n)}
    assert of("sim-n200-x+0.0-y+3.0-a+3-") == {"t1": "move down", "t2": "don't rotate", "shape": "200"}
    model = tmp_path / "shape.skops"
    run = cli("train", protocol_dataset, "--task", "shape", "--model", "rndf", "-o", model, "-d", "100")
    assert run.code == 0, run.err
    assert "rndf for shape trained on 135 trials" in run.out
    out = ("--dataset", tmp_path / "predicted", "--rrd", tmp_path / "rrd")
    run = cli("predict", model, protocol_dataset, *out)
    assert run.code == 0, run.err
    assert "of 135 labelled trials predicted right" in run.out
    (name,) = [i for i in labels if i.startswith("sim-n4-x+3.0-y+0.0-a+3-")]
    predicted = Dataset(tmp_path / "predicted")[name]
    (made,) = predicted.meta.predictions["shape"]
    assert made["model"] == "rndf (shape)"
    rrd = tmp_path / "rrd" / f"{name}.rrd"
    df = RrdReader(rrd).stream().collect().reader(index="time", contents="/predictions/**").to_pandas()
    lane = [s[0] for s in df["/predictions/shape:StateChange:state"].dropna()]
    assert lane == [f"{made['label']} ({made['confidence']:.2f})"]  # the label and how sure the model is
    assert cli("train", protocol_dataset, "--task", "t1", "-o", tmp_path / "m.pkl").code == 2
    assert cli("predict", tmp_path / "m.pkl", protocol_dataset).code == 2  # no such model file


def test_the_papers_experiment(cli, protocol_dataset, tmp_path):
    run = cli("experiment", "paper", protocol_dataset, "-o", tmp_path / "report", "--folds", "3")
    assert run.code == 0, run.err
    tables = pd.read_csv(tmp_path / "report" / "tables.csv")
    assert len(tables) == 16 + 12 + 3 + 10 + 1
    assert set(tables["table"].str.split(" \\(").str[0]) == {"Table 1", "Table 2", "Inputs", "Table 4",
                                                             "Shape recognition"}  # fmt: skip
    measured = tables.dropna(subset=["kfold_mean"])
    assert len(measured) >= 30
    assert measured["kfold_mean"].between(0, 100).all()
    mlp = tables[(tables["table"].str.startswith("Table 1")) & (tables["model"] == "MLP")]
    assert list(mlp["paper"]) == [68.67, 53.16]
    text = (tmp_path / "report" / "README.md").read_text()
    assert "## What holds on this data" in text
    assert "T1 is easier than T2" in text
    round_t2 = tables[(tables["setting"] == "n=200") & (tables["task"] == "t2")]
    assert round_t2["note"].iloc[0].startswith("one class only")  # a round peg never needs to rotate


def test_the_policy_inserts_where_random_moves_do_not(cli, protocol_dataset, tmp_path):
    model = tmp_path / "t1.skops"
    assert (
        cli("train", protocol_dataset, "--task", "t1", "-o", model, "-d", "20", "-l", "20", "-u", "219").code
        == 0
    )
    run = cli("policy", model, "--shape", "4", "--episodes", "4", "--rrd", tmp_path / "episodes")
    assert run.code == 0, run.err
    assert "n = 4, mlp (t1): 4 episodes," in run.out
    learned = float(run.out.split("episodes, ")[1].split(" %")[0])
    random = cli("policy", "--shape", "4", "--episodes", "4", "--max-actions", "8")
    assert float(random.out.split("episodes, ")[1].split(" %")[0]) < learned
    path = tmp_path / "episodes" / "policy-n4-s0.rrd"
    assert len(RrdReader(path).blueprints()) == 1
    df = RrdReader(path).stream().collect().reader(index="step", contents="/policy/**").to_pandas()
    moves = [s[0] for s in df["/policy/t1:StateChange:state"].dropna()]
    assert moves
    # Each push's answer, numbered: "3: move up (1.00)".
    assert [m.split(": ")[0] for m in moves] == [str(k + 1) for k in range(len(moves))]
    assert {m.split(": ", 1)[1].rsplit(" (", 1)[0] for m in moves} <= set(T1_CLASSES)
    t2 = tmp_path / "t2.skops"
    assert (
        cli("train", protocol_dataset, "--task", "t2", "-o", t2, "-d", "20", "-l", "20", "-u", "219").code
        == 0
    )
    assert cli("policy", t2, "--shape", "4", "--episodes", "1").code == 2  # a t2 model where t1 belongs


def test_the_papers_experiment_on_a_cluster(protocol_dataset, tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    few = list(Dataset(protocol_dataset))[:5]  # too few to train on: every cell says so, quickly
    Dataset.create(tmp_path / "few").write(few)
    command = [str(Path(sys.executable).parent / "ftlog"), "experiment", "paper", str(tmp_path / "few"),
               "-o", str(tmp_path / "there"), "--folds", "3", "--cluster", "local:2"]  # fmt: skip
    done = subprocess.run(command, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    tables = pd.read_csv(tmp_path / "there" / "tables.csv")
    assert len(tables) == 16 + 12 + 3 + 10 + 1
    assert tables["note"].str.contains("only").all()  # too few to train on, every cell
    shapes = tables[tables["task"] == "shape"]
    assert list(shapes["note"]) == ["only 5 trials"]  # all five came back from the workers


def test_meta_that_replaces_a_trials_own_value_is_a_warning(cli, protocol_dataset, tmp_path):
    """`--meta shape_sides=5` on a dataset is no filter: it relabels every other shape, and says so."""
    train = ("train", protocol_dataset, "--task", "t1", "-d", "20", "-l", "20", "-u", "219", "-o")
    run = cli(*train, tmp_path / "m.skops", "--meta", "shape_sides=5")
    assert run.code == 0, run.err
    assert "WARNING: the metadata given (--meta, a sidecar, --name-pattern) replaced" in run.err
    assert "values of 108 of 135 trials (the first: shape_sides" in run.err
    quiet = cli(*train, tmp_path / "n.skops", "--meta", "operator=kim")
    assert quiet.code == 0, quiet.err
    assert "WARNING" not in quiet.err  # a new field replaces nothing


def test_train_refuses_an_output_it_cannot_write_before_reading_anything(cli, tmp_path):
    """`train -o x.txt` was refused only after the trials were read and the model trained."""
    nothing = tmp_path / "nothing"
    nothing.mkdir()  # no recording in it: reading it first would fail on that instead
    for out, said in ((tmp_path / "x.txt", "a model file must end in .skops"),
                      (tmp_path / "missing" / "m.skops", "does not exist")):  # fmt: skip
        run = cli("train", nothing, "--task", "t1", "-o", out)
        assert run.code == 2, run.err
        (line,) = [line for line in run.err.splitlines() if line.strip()]
        assert said in line, line


def _without_pose(trial):
    """Return the trial as a bare F/T recording: no pose, no offset (a rostopic dump of the wrench)."""
    from dataclasses import replace

    columns = {c: trial[c] for c in ("t", "Fx", "Fy", "Fz", "Mx", "My", "Mz")}
    return type(trial)(columns, replace(trial.meta, offset=None, id=trial.meta.id + "-bare"))


def test_label_passes_over_a_trial_with_nothing_to_label_from_and_says_so(cli, tmp_path):
    """The bundled demo dataset holds a wrench-only dump: `ftlog label` failed on the whole dataset."""
    from ftlog.sim.synthetic import make_trial

    trials = [make_trial(offset=(0.003, 0.0, 0.0), seed=s, duration=3.0) for s in range(2)]
    ftlog.save([*trials, _without_pose(trials[0])], tmp_path / "ds")
    run = cli("label", tmp_path / "ds")
    assert run.code == 0, run.err
    assert "2 trials labelled" in run.out
    assert "1 trial left unlabelled, with nothing to label from" in run.err
    labels = {t.meta.id: t.meta.labels for t in ftlog.load(tmp_path / "ds")}
    assert labels["synthetic-n4-s0"]["t1"] == labels["synthetic-n4-s1"]["t1"] == "move left"
    assert "t1" not in labels["synthetic-n4-s0-bare"]  # left as it was
    ftlog.save([_without_pose(trials[1])], tmp_path / "bare")
    run = cli("label", tmp_path / "bare")
    assert run.code == 2
    assert "not one of 1 trial has a pose or an offset to label from" in run.err
