"""Every hint ftlog prints leads to a command that works: the corpus's failing cases, their hints followed."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import ftlog

from ..bags import signal, typestore, write_ros1

HEAD = "t,Fx,Fy,Fz,Mx,My,Mz\n"


def _rows(n: int = 300, time: Callable[[int], str] = lambda i: f"{i / 100}") -> str:
    return "".join(f"{time(i)},{0.1 * i},0.2,{-0.1 * i},0.01,0.02,0.03\n" for i in range(n))


def _no_wrench_names(folder: Path) -> tuple[Path, dict[str, str]]:
    path = folder / "lab.csv"
    path.write_text("t,a,b,c,d,e,f\n" + _rows())
    return path, {"COL": "a,b,c,d,e,f"}  # --map Fx=COL,… takes them in order


def _no_time(folder: Path) -> tuple[Path, dict[str, str]]:
    path = folder / "lab.csv"
    path.write_text(
        "Fx,Fy,Fz,Mx,My,Mz\n" + "".join(",".join(r.split(",")[1:]) for r in _rows().splitlines(keepends=True))
    )
    return path, {"HZ": "100"}


def _sample_index(folder: Path) -> tuple[Path, dict[str, str]]:
    path = folder / "lab.csv"
    path.write_text(HEAD + _rows(time=str))
    return path, {"HZ": "100"}


def _shuffled(folder: Path) -> tuple[Path, dict[str, str]]:
    lines = _rows().splitlines(keepends=True)
    rng = np.random.default_rng(0)
    order = rng.permutation(len(lines))
    path = folder / "lab.csv"
    path.write_text(HEAD + "".join(lines[i] for i in order))
    return path, {}


def _no_header_stamps(folder: Path) -> tuple[Path, dict[str, str]]:
    store = typestore(ros1=True)
    stamps, values = signal(100)
    kind = "geometry_msgs/msg/Wrench"
    vector = store.types["geometry_msgs/msg/Vector3"]
    messages = [("/ft", kind, int(s), store.types[kind](force=vector(*v[:3]), torque=vector(*v[3:])))
                for s, v in zip(stamps, values, strict=True)]  # fmt: skip
    return write_ros1(folder / "lab.bag", messages), {}


CASES = {
    "no F/T names": (_no_wrench_names, [], r"--map \S+"),
    "no time column": (_no_time, [], r"--rate HZ"),
    "a sample index": (_sample_index, [], r"--rate HZ"),
    "shuffled rows": (_shuffled, [], r"--reorder"),
    "no header stamps": (_no_header_stamps, ["--time-source", "header"], r"--time-source log"),
}


def _follow(hint: str, fill: dict[str, str]) -> list[str]:
    """Turn the hint's text ('--map Fx=COL,Fy=COL,…') into arguments, its placeholders filled."""
    option, _, value = hint.partition(" ")
    if "=COL" in value:
        columns = iter(fill["COL"].split(","))
        value = re.sub(r"=COL", lambda _: "=" + next(columns), value)
    for placeholder, given in fill.items():
        value = value.replace(placeholder, given)
    return [option, value] if value else [option]


@pytest.mark.parametrize("case", CASES)
def test_the_hint_of_a_failing_case_leads_to_a_command_that_works(tmp_path: Path, cli, case: str) -> None:
    make, extra, pattern = CASES[case]
    path, fill = make(tmp_path)
    failed = cli("convert", path, *extra, "-o", tmp_path / "ds")
    assert failed.code != 0, failed.err
    error = failed.err.strip().splitlines()[-1]
    found = re.search(pattern, error)
    assert found is not None, error
    args = _follow(found.group(0), fill)
    kept = [] if args[0] in extra else extra  # the hint names another value of an option given
    done = cli("convert", path, *kept, *args, "-o", tmp_path / "ds")
    assert done.code == 0, f"{error}\n-> {args}\n{done.err}"
    (trial,) = ftlog.load(tmp_path / "ds")
    assert len(trial) in (100, 300)
    assert np.all(np.diff(trial["t"]) > 0)


def test_a_warnings_hint_followed_clears_the_warning(tmp_path: Path, cli) -> None:
    path = tmp_path / "lab.csv"
    path.write_text("t,Fx,Fy,Fz,Mx,My,Mz,Px,Py,Pz\n" + "".join(
        f"{i / 100},{0.1 * i},0.2,{-0.1 * i},0.01,0.02,0.03,{400 + i},{100},{50}\n" for i in range(300)
    ))  # fmt: skip
    warned = cli("convert", path, "-o", tmp_path / "ds")
    assert warned.code == 0
    found = re.search(r"pass (--units \S+)", warned.err)
    assert found is not None, warned.err
    option, value = found.group(1).split(" ", 1)
    clean = cli("convert", path, option, value, "-o", tmp_path / "ds2")
    assert clean.code == 0
    assert "WARNING" not in clean.err, clean.err
    assert ftlog.load(tmp_path / "ds2")[0]["Px"][0] == pytest.approx(0.4)
