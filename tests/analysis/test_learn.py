"""Labels, features, classifiers and the paper's experiment, on simulated trials and by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
import skops.io as sio

from ftlog.analysis.classify import MODELS, load_model, pipeline, predict, save_model, train
from ftlog.analysis.features import FeatureParams, feature_matrix, features
from ftlog.analysis.labels import label_trial, symmetric_angle, t1_label, t2_label, theta_limit
from ftlog.analysis.scaling import ChannelMaxAbs
from ftlog.core.schema import Offset
from ftlog.errors import OptionsError
from ftlog.sim import Protocol, SceneParams, simulate
from ftlog.sim.synthetic import make_trial

SMALL = FeatureParams(d=10, l=20, u=119)  # 2 s trials: samples 20..119 in 10 frames


@pytest.mark.parametrize(
    ("x", "y", "label"),
    [(3, 1, "move left"), (-3, 1, "move right"), (1, 3, "move down"), (1, -3, "move up"),
     (2, 2, "move left"), (-2, -2, "move right"), (2, -2, "move left"), (-2, 2, "move right"),
     (0, 0, "move right")],
)  # fmt: skip
def test_t1_moves_against_the_larger_error_on_every_quadrant_and_diagonal(x, y, label):
    assert t1_label(x / 1e3, y / 1e3) == label


def test_t2_and_its_angle_limit():
    square = theta_limit(4, 0.0005)
    assert math.degrees(square) == pytest.approx(1.46, abs=0.01)
    assert theta_limit(4, 0.001) > square > theta_limit(3, 0.0005)  # more clearance, more room
    assert theta_limit(200, 0.0005) == math.inf  # a round peg fits at any angle
    assert t2_label(square, square) == "rotate right"
    assert t2_label(-square, square) == "rotate left"
    assert t2_label(0.9 * square, square) == "don't rotate"
    assert symmetric_angle(math.radians(93), 4) == pytest.approx(math.radians(3))  # a square turned 90 fits
    assert symmetric_angle(math.radians(-117), 3) == pytest.approx(math.radians(3))
    assert symmetric_angle(1.0, 200) == 1.0


def test_label_trial_uses_the_pose_at_contact_and_falls_back_to_the_offset():
    trial = make_trial(shape_sides=4, offset=(0.003, -0.001, math.radians(3)), seed=1, duration=2.0)
    labelled = label_trial(trial)
    assert labelled.meta.labels == {"t1": "move left", "t2": "rotate right", "shape": "4"}
    assert label_trial(trial, theta_l=math.radians(5)).meta.labels["t2"] == "don't rotate"
    no_pose = type(trial)({k: v for k, v in trial.to_dict().items() if k not in ("Px", "Py", "Pz", "Az")},
                          trial.meta.replaced(offset=Offset(-0.001, 0.004, 0.0)))  # fmt: skip
    assert label_trial(no_pose).meta.labels["t1"] == "move down"


def test_features_are_frame_means_and_the_remainder_is_left_out():
    trial = make_trial(seed=2, duration=12.0)
    params = FeatureParams(d=800, l=200, u=1000)  # the paper's Table 1: one frame of 800
    assert params.frames == 1
    vector = features(trial, params)
    assert vector == pytest.approx([np.mean(trial[c][200:1000]) for c in ("Fx", "Fy", "Mx", "My")])
    fine = features(trial, FeatureParams(d=50, l=200, u=1000, channels=("Fz",)))
    assert len(fine) == 16
    assert fine[3] == pytest.approx(np.mean(trial["Fz"][350:400]))
    with pytest.raises(OptionsError, match=r"the features need samples 200\.\.1000"):
        features(make_trial(seed=2, duration=5.0), params)
    with pytest.raises(OptionsError, match="channels must be among"):
        FeatureParams(channels=("Fq",))
    with pytest.raises(OptionsError, match="need its onset"):
        features(trial, FeatureParams(relative_to="contact"))


def test_scaling_is_fitted_on_the_training_split_only():
    train_x = np.array([[1.0, -2.0, 10.0, 5.0], [0.5, 1.0, -20.0, 2.0]])  # two channels of two frames
    scaler = ChannelMaxAbs(frames=2).fit(train_x)
    assert list(scaler.scale_) == [2.0, 20.0]
    test_x = np.array([[4.0, 0.0, 40.0, 0.0]])  # larger than anything seen: not rescaled to 1
    assert list(scaler.transform(test_x)[0]) == [2.0, 0.0, 2.0, 0.0]


@pytest.fixture(scope="module")
def simulated():
    trials = []
    for k, (x, y) in enumerate([(a, b) for a in (-4.5, -1.5, 1.5, 4.5) for b in (-4.5, -1.5, 1.5, 4.5)]):
        angle = math.radians((-3, 0, 3)[k % 3])
        trial = simulate((x / 1e3, y / 1e3, angle), scene=SceneParams(shape_sides=4),
                         protocol=Protocol(duration=2.0, seed=k))  # fmt: skip
        trials.append(label_trial(trial))
    return trials


def test_every_classifier_trains_and_is_reproducible(simulated):
    x = feature_matrix(simulated, SMALL)
    y = np.array([t.meta.labels["t1"] for t in simulated])
    for model in MODELS:
        first = pipeline(model, SMALL).fit(x, y).predict(x)
        again = pipeline(model, SMALL).fit(x, y).predict(x)
        assert list(first) == list(again), model
    mlp = pipeline("mlp", SMALL).named_steps["classify"]
    assert (mlp.hidden_layer_sizes, mlp.solver, mlp.activation) == ((100, 50), "lbfgs", "relu")


def test_model_files_round_trip_and_refuse_what_they_should(simulated, tmp_path):
    model = train(simulated, task="t1", model="mlp", params=SMALL)
    assert model.classes == ["move down", "move left", "move right", "move up"]
    path = save_model(model, tmp_path / "t1.skops")
    back = load_model(path)
    assert back.params == SMALL
    assert back.rate == 100.0
    assert back.predict(simulated) == model.predict(simulated)
    done = predict(back, simulated[:2])
    (made,) = done[0].meta.predictions["t1"]
    assert made["time"] == pytest.approx(simulated[0]["t"][119])
    assert 0 < made["confidence"] <= 1
    fast = simulated[0].with_meta(simulated[0].meta.replaced(sample_rate=1000.0))
    with pytest.raises(OptionsError, match="sampled at 1000 Hz, but the model was trained on 100 Hz"):
        back.predict([fast])
    sio.dump({"task": "t1", "payload": Evil()}, tmp_path / "evil.skops")
    with pytest.raises(OptionsError, match=r"types ftlog does not trust: tests\.analysis\.test_learn\.Evil"):
        load_model(tmp_path / "evil.skops")
    (tmp_path / "junk.skops").write_bytes(b"not a zip")
    with pytest.raises(OptionsError, match="not an ftlog model file"):
        load_model(tmp_path / "junk.skops")
    with pytest.raises(OptionsError, match="nothing to learn"):
        train(simulated[:1] * 3, task="t1", params=SMALL)


class Evil:
    """A class no model file should make ftlog construct."""


@pytest.mark.parametrize("relative_to", ["start", "contact"])
def test_a_prediction_starts_where_the_window_it_was_made_from_starts(relative_to):
    """The stored start ignored l: a `-l 200` bar began at 0 s, not at 2 s (or 2 s after contact)."""
    params = FeatureParams(d=10, l=200, u=299, relative_to=relative_to)
    trials = [label_trial(make_trial(offset=(x, 0.0, 0.0), seed=s, duration=6.0))
              for s, x in enumerate((0.003, -0.003) * 4)]  # fmt: skip
    if relative_to == "contact":
        trials = [t.with_meta(t.meta.replaced(phase_boundaries={"contact": 1.5})) for t in trials]
    model = train(trials, task="t1", model="lda", params=params)
    (made,) = predict(model, trials[:1])[0].meta.predictions["t1"]
    t = np.asarray(trials[0]["t"])
    first = 0 if relative_to == "start" else int(np.searchsorted(t, 1.5))
    assert made["start"] == pytest.approx(t[first + 200])  # 2.0 s at 100 Hz: the window's first sample
    assert made["time"] == pytest.approx(t[first + 299])  # its last: where the prediction is made
