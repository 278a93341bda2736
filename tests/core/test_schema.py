import numpy as np
import pytest

from ftlog.core.schema import WRENCH, Counts, Offset, Trial, TrialMeta
from ftlog.errors import SchemaError


def columns(n=5):
    cols = {"t": np.arange(n) / 100.0}
    cols.update({k: np.zeros(n) for k in WRENCH})
    return cols


def test_missing_counter_and_pose_are_filled():
    trial = Trial(columns(), TrialMeta(id="a"))
    assert trial.columns == ("t", "cont", *WRENCH, "Px", "Py", "Pz", "Az")
    assert trial["cont"].dtype == np.int64
    assert list(trial["cont"]) == [0, 1, 2, 3, 4]
    assert np.isnan(trial["Px"]).all()
    assert not trial.has_pose


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"Fx": np.zeros(5, dtype=np.float32)}, "column 'Fx' has dtype float32, expected float64"),
        ({"cont": np.arange(5.0)}, "column 'cont' has dtype float64, expected int64"),
        ({"Fy": np.zeros(4)}, "column 'Fy' has 4 rows, column 't' has 5"),
        ({"Fz": np.array([0, 0, np.nan, 0, 0.0])}, r"column 'Fz' has a non-finite value \(nan\) at row 2"),
        ({"Mx": np.array([0, 0, 0, np.inf, 0.0])}, "column 'Mx' has a non-finite value .* at row 3"),
        ({"t": np.array([0, 0.1, 0.2, 0.15, 0.3])}, "column 't' goes backwards at row 3"),
        ({"Az": np.array([0, 0, np.inf, 0, 0.0])}, "column 'Az' has an infinite value at row 2"),
        ({"phase": np.array([0, 1, 3, 2, 2], dtype=np.int8)}, "column 'phase' has value 3 at row 2"),
        ({"force": np.zeros(5)}, "unknown column 'force'"),
    ],
)
def test_validation_names_column_and_row(change, message):
    with pytest.raises(SchemaError, match=message):
        Trial({**columns(), **change}, TrialMeta(id="a"))


def test_columns_are_read_only_and_the_input_is_untouched():
    cols = columns()
    trial = Trial(cols, TrialMeta(id="a"))
    with pytest.raises(ValueError, match="read-only"):
        trial["Fx"][0] = 1.0
    cols["Fx"][0] = 2.0  # the caller's array stays writable (the trial holds a read-only view)
    changed = trial.with_columns(Fx=np.ones(5))
    assert changed["Fx"][0] == 1.0


def test_required_column_missing():
    cols = columns()
    del cols["Mz"]
    with pytest.raises(SchemaError, match="column 'Mz' is missing"):
        Trial(cols, TrialMeta(id="a"))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"id": ""}, "trial id must be a non-empty string"),
        ({"id": "a", "shape_sides": 2}, "shape_sides must be an integer >= 3"),
        ({"id": "a", "shape_sides": True}, "shape_sides must be an integer"),
        ({"id": "a", "clearance": float("nan")}, "clearance must be a finite number"),
        ({"id": "a", "offset": Offset(float("inf"), 0, 0)}, "offset.x must be finite"),
        ({"id": "a", "schema_version": 99}, "newer than this ftlog"),
    ],
)
def test_meta_validation(kwargs, message):
    with pytest.raises(SchemaError, match=message):
        TrialMeta(**kwargs)


def test_meta_dict_round_trip_keeps_unknown_keys_as_user_fields():
    meta = TrialMeta(id="a", shape_sides=4, offset=Offset(0.001, -0.002, 0.1), labels={"t1": "left"})
    data = meta.to_dict()
    assert TrialMeta.from_dict(data) == meta
    data["operator"] = "kim"
    assert TrialMeta.from_dict(data).user == {"operator": "kim"}


def test_counts_balance():
    assert Counts(read={"a": 10}, written=7, merged=1, dropped={"x": 2}).balanced()
    assert not Counts(read={"a": 10}, written=7).balanced()


def test_trial_views_are_numpy(trial):
    assert trial.wrench.shape == (len(trial), 6)
    frame = trial.to_pandas()
    assert list(frame.columns) == list(trial.columns)
    assert frame.attrs["ftlog"]["id"] == trial.meta.id
    assert trial == trial.with_columns()
    assert trial != trial.with_columns(Fx=trial["Fx"] + 1.0)


def test_an_error_message_shows_values_not_numpy_reprs():
    import numpy as np

    from ftlog.errors import OptionsError

    made = OptionsError(f"the label {np.str_('move left')!r} at {np.float64(1.5)!r}, row {np.int64(3)!r}")
    assert str(made) == "the label 'move left' at 1.5, row 3"
