"""Class 13: an orientation in degrees is told from its values or its name, never stored as ±180 rad."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ftlog


def _log(path: Path, yaw_name: str, yaw_deg: np.ndarray) -> Path:
    n = len(yaw_deg)
    rows = (f"{i / 100},{i % 7},2,-30,0.1,0.2,0.3,0.001,0.002,0.01,{a:.6f}" for i, a in enumerate(yaw_deg))
    path.write_text(f"t,Fx,Fy,Fz,Mx,My,Mz,Px,Py,Pz,{yaw_name}\n" + "\n".join(rows) + "\n")
    assert n
    return path


def _notes(trial: ftlog.Trial) -> str:
    return " ".join(trial.meta.source.notes)


def test_degrees_past_two_pi_are_converted_with_a_note(tmp_path: Path) -> None:
    yaw = np.linspace(-179.5, 179.5, 400)
    (trial,) = ftlog.load(_log(tmp_path / "a.csv", "Az", yaw))
    assert np.allclose(trial["Az"], np.radians(yaw), atol=1e-6)
    assert "degrees" in _notes(trial)
    assert "--units angle=" in _notes(trial)  # how to say otherwise


@pytest.mark.parametrize("name", ["yaw_deg", "Az_deg", "heading_degrees"])
def test_a_name_that_says_degrees_is_read_in_degrees(tmp_path: Path, name: str) -> None:
    yaw = np.linspace(-3.0, 3.0, 300)  # small angles: only the name can tell
    (trial,) = ftlog.load(_log(tmp_path / "b.csv", name, yaw))
    assert np.allclose(trial["Az"], np.radians(yaw), atol=1e-6)
    assert "WARNING" not in _notes(trial)


def test_radians_stay_radians(tmp_path: Path) -> None:
    yaw = np.linspace(-3.1, 3.1, 300)
    (trial,) = ftlog.load(_log(tmp_path / "c.csv", "Az", yaw))
    assert np.allclose(trial["Az"], yaw, atol=1e-6)


def test_an_angle_given_as_radians_past_two_pi_is_a_warning(tmp_path: Path) -> None:
    yaw = np.linspace(-170.0, 170.0, 300)
    (trial,) = ftlog.load(_log(tmp_path / "d.csv", "Az", yaw), units={"angle": "rad"})
    warned = [n for n in trial.meta.source.notes if n.startswith("WARNING")]
    assert any("--units angle=deg" in n for n in warned)
