"""Phase segmentation: accuracy against the simulator's truth, the odd trials, tare, alignment, Rerun."""

from __future__ import annotations

import numpy as np
import pytest
from rerun.chunk import RrdReader

from ftlog.analysis.segment import align, apply, segment, segmenter
from ftlog.core.schema import Trial, TrialMeta
from ftlog.errors import OptionsError
from ftlog.sim import Protocol, SceneParams, simulate

RATE = 100.0


def _trial(fz: np.ndarray, *, fx: np.ndarray | None = None, name: str = "hand") -> Trial:
    n = len(fz)
    rng = np.random.default_rng(7)
    noise = {c: rng.normal(0, 0.5, n) for c in ("Fx", "Fy", "Mx", "My", "Mz")}
    columns = {
        "t": np.arange(n) / RATE,
        "cont": np.arange(n, dtype=np.int64),
        **noise,
        "Fz": fz + rng.normal(0, 0.5, n),
    }
    if fx is not None:
        columns["Fx"] = columns["Fx"] + fx
    return Trial(columns, TrialMeta(id=name, sample_rate=RATE))


def _push(n: int = 800, onset: int = 200, settle: int = 260, lift: int | None = None) -> np.ndarray:
    fz = np.zeros(n)
    ramp = np.linspace(0, 1, settle - onset)
    fz[onset:settle] = -30 * ramp + 8 * np.sin(ramp * 12) * (1 - ramp)
    fz[settle:] = -30
    if lift is not None:
        fz[lift:] = 0
    return fz


@pytest.mark.parametrize("method", ["threshold", "ruptures"])
@pytest.mark.parametrize(("shape", "offset", "height"), [(3, (0.0045, 0.0), 0.004), (6, (0.0, -0.003), 0.006),
                                                         (200, (0.0015, 0.0015), 0.003)])  # fmt: skip
def test_boundaries_match_the_simulators_truth(method, shape, offset, height):
    trial = simulate((*offset, 0.0), scene=SceneParams(shape_sides=shape),
                     protocol=Protocol(duration=3.0, seed=shape, start_height=height))  # fmt: skip
    found = segment(trial, method)
    truth = trial.meta.user
    assert found.status == "ok"
    assert found.contact == pytest.approx(truth["true_contact_time"], abs=0.011)
    assert found.settled == pytest.approx(truth["true_settling_time"], abs=0.1)
    assert found.loss is None
    phase = found.phase
    assert list(np.unique(phase)) == [0, 1, 2]
    assert np.all(np.diff(phase) >= 0)  # non-contact, then transient, then steady
    assert found.confidence > 0.8


def test_no_contact_contact_at_start_and_never_settling():
    assert segment(_trial(np.zeros(500))).status == "no-contact"
    assert segment(_trial(np.zeros(500))).contact is None
    pressed = segment(_trial(np.full(500, -30.0)))
    assert pressed.status == "contact-at-start"
    assert pressed.contact == 0.0
    shaking = _push()
    shaking[200:] = -15 + 10 * np.sin(np.arange(600) / 3)  # in contact, never steady
    found = segment(_trial(shaking))
    assert found.status == "never-settled"
    assert found.contact == pytest.approx(2.0, abs=0.03)
    assert found.settled is None
    assert set(np.unique(found.phase)) == {0, 1}  # not forced into three phases
    for method in ("threshold", "ruptures"):
        assert segment(_trial(np.zeros(500)), method).status == "no-contact"


def test_contact_loss_when_the_peg_lifts_off():
    found = segment(_trial(_push(lift=600)))
    assert found.status == "ok"
    assert found.loss == pytest.approx(6.0, abs=0.03)
    assert np.all(found.phase[605:] == 0)
    assert found.phase[400] == 2


def test_tare_removes_a_bias_and_is_recorded():
    biased = _trial(_push() + 12.0)  # an untared sensor: 12 N before contact
    found = segment(biased)  # the flat start is taken as the sensor's bias (tare 'auto')
    assert found.status == "ok"
    assert found.contact == pytest.approx(2.0, abs=0.03)
    assert found.tare[2] == pytest.approx(12.0, abs=0.2)
    assert found.row()["tare"] == pytest.approx(12.0, abs=0.3)
    done = apply(biased, found)
    assert np.mean(done["Fz"][:150]) == pytest.approx(0.0, abs=0.2)
    assert done.meta.user["segmentation"]["tare"][2] == pytest.approx(12.0, abs=0.2)
    assert done.meta.phase_boundaries["contact"] == found.contact
    untouched = segment(biased, tare="off")  # taken as tared: it seems to push at once
    assert untouched.status == "contact-at-start"
    assert untouched.confidence < 0.5  # a flat start: maybe a bias, never sure
    assert segment(biased, tare=True).contact == found.contact  # 'on', as before


def test_the_automatic_tare_changes_nothing_on_a_tared_recording():
    tared = _trial(_push())
    auto, off = segment(tared), segment(tared, tare="off")
    assert auto.tare is None
    assert (auto.status, auto.contact, auto.settled) == (off.status, off.contact, off.settled)
    for method in ("threshold", "ruptures"):
        assert segment(tared, method).tare is None


def test_a_sensor_that_zeroes_itself_after_a_few_samples():
    fz = _push()
    fz[:6] += 10.0  # its bias for 60 ms, then it zeroes itself
    found = segment(_trial(fz))
    assert found.status == "ok"
    assert found.contact == pytest.approx(2.0, abs=0.03)
    assert found.zeroed == pytest.approx(0.06, abs=0.011)
    assert found.tare is None
    assert np.all(found.phase[:150] == 0)


def test_a_press_from_the_start_is_contact_and_a_moving_one_is_sure():
    flat = segment(_trial(np.full(500, -30.0)))  # past any sensor bias (max_bias 15 N)
    assert flat.status == "contact-at-start"
    assert flat.confidence <= 0.95
    ramp = np.r_[np.linspace(-10, -30, 60), np.full(440, -30.0)]  # still pressing in at the start
    moving = segment(_trial(ramp))
    assert moving.status == "contact-at-start"
    assert moving.confidence == 1.0
    with pytest.raises(OptionsError, match="tare 'sometimes'"):
        segment(_trial(ramp), tare="sometimes")


def test_apply_and_align_put_the_phases_in_the_trial(tmp_path):
    from ftlog.view.rrdfiles import save_rrd

    trial = _trial(_push())
    done = apply(trial, segment(trial))
    assert done.meta.phase_boundaries.keys() == {"contact", "settled"}
    assert done.meta.user["segmentation"]["status"] == "ok"
    aligned = align(done)
    onset = int(np.flatnonzero(aligned["phase"] > 0)[0])
    assert aligned["t"][onset] == pytest.approx(0.0)
    assert aligned.meta.phase_boundaries["contact"] == 0.0
    with pytest.raises(OptionsError, match="no contact onset"):
        align(trial)
    path = save_rrd(done, tmp_path / "seg.rrd")
    df = RrdReader(path).stream().collect().reader(index="time", contents="/phase").to_pandas()
    states = [s[0] for s in df["/phase:StateChange:state"].dropna()]
    assert states == ["0", "1", "2"]


def test_parameters_are_keywords_and_unknown_ones_are_refused():
    method = segmenter("threshold", k_on=8.0, settle_band=0.5)
    assert method.k_on == 8.0
    assert method.params()["settle_band"] == 0.5
    with pytest.raises(OptionsError, match="no parameter 'k_onn'"):
        segmenter("threshold", k_onn=8.0)
    with pytest.raises(OptionsError, match="unknown segmentation method"):
        segmenter("magic")
    with pytest.raises(OptionsError, match="fit a trial"):
        segmenter().predict()


def test_real_bags_get_a_contact_onset(realdata):
    from ftlog.converters import read

    for name, window in (("Test_metal_1", (0.5, 1.0)), ("Test_st_1", (1.9, 2.4))):
        (trial,) = read(realdata / "ros1" / f"{name}.bag")
        found = segment(trial)
        assert found.contact is not None
        assert window[0] <= found.contact <= window[1], (name, found.contact)
        assert found.loss is not None  # the pushes end before the recordings do
