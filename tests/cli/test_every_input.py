"""Every command that reads inputs takes every kind of input in samples/ the same way."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from rerun.chunk import RrdReader

from ..conftest import SAMPLES

KINDS = {
    "csv folder with sidecars": SAMPLES / "paper",
    "csv file": SAMPLES / "paper" / "peg4_x+1.5_y-3.0_a+0.csv",
    "plotjuggler csv": SAMPLES / "plotjuggler" / "push_plotjuggler.csv",
    "rostopic csv": SAMPLES / "rostopic" / "push_rostopic_wrench.csv",
    "ros1 bag": SAMPLES / "sim" / "sim-n4-x+3.0-y+0.0-a+0-s0.bag",
    "ros2 bag": SAMPLES / "sim" / "sim-n6-x+0.0-y-3.0-a+0-s1",
    "mcap": SAMPLES / "sim" / "sim-n200-x-1.5-y+1.5-a+0-s2.mcap",
    "folder of everything": SAMPLES,
}
WINDOW = ("-d", "10", "-l", "0", "-u", "99")  # the samples are 4-10 s long: a short window fits all


@pytest.fixture(scope="module")
def samples_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from ftlog.cli import main

    out = tmp_path_factory.mktemp("every") / "ds"
    assert main(["convert", str(SAMPLES), "-o", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def shape_model(samples_dataset: Path) -> Path:
    from ftlog.cli import main

    model = samples_dataset.parent / "shape.skops"
    shaped = [str(SAMPLES / "paper"), str(SAMPLES / "sim")]  # the trials whose shape is known
    assert main(["train", *shaped, "--task", "shape", "--model", "dt", "-o", str(model), *WINDOW]) == 0
    return model


def _count(cli, path: Path) -> int:
    run = cli("info", path, "--json")
    assert run.code == 0, run.err
    return int(json.loads(run.out)["trials"])


@pytest.mark.parametrize("kind", [*KINDS, "dataset"])
def test_every_command_reads_every_kind(kind, cli, tmp_path, samples_dataset, shape_model):
    path = samples_dataset if kind == "dataset" else KINDS[kind]
    trials = _count(cli, path)
    assert trials >= 1
    run = cli("convert", path, "-o", tmp_path / "ds")
    assert run.code == 0, run.err
    assert _count(cli, tmp_path / "ds") == trials
    run = cli("segment", path, "--out", tmp_path / "phases.json")
    assert run.code == 0, run.err
    assert len(json.loads((tmp_path / "phases.json").read_text())) == trials
    run = cli("export", path, "-o", tmp_path / "csv", "--to", "csv")
    assert run.code == 0, run.err
    assert len(list((tmp_path / "csv").glob("*.csv"))) == trials
    run = cli("view", path, "--save", tmp_path / "all.rrd")
    assert run.code == 0, run.err
    assert len(RrdReader(tmp_path / "all.rrd").recordings()) == trials
    run = cli("predict", shape_model, path)
    assert run.code == 0, run.err
    assert run.out.count(": ") >= trials
    run = cli("train", path, "--task", "t1", "--model", "dt", "-o", tmp_path / "t1.skops", *WINDOW)
    # Trials without pose or with one label cannot train t1: a one-line error that says so, or a model.
    assert run.code == 0 or (run.err.startswith("ftlog: error: ") and run.err.count("\n") == 1), run.err
