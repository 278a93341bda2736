"""The CI gate of segmentation: phase tables on disk, checks, drift against a baseline, JUnit reports."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

import pandas as pd

from ftlog.analysis.segment import BOUNDARIES
from ftlog.core.vocab import LOW_CONFIDENCE, OK
from ftlog.errors import OptionsError
from ftlog.store.atomic import write_atomically

TABLE_SUFFIXES = (".csv", ".json", ".parquet")
COLUMNS = ("trial", "method", "status", *BOUNDARIES, "confidence", "noise", "tare")  # tare: N subtracted


def write_table(rows: Sequence[Mapping[str, Any]], path: Path) -> Path:
    """Write segmentation rows as CSV, JSON (a list of objects) or Parquet, by the suffix; atomically."""
    if path.suffix not in TABLE_SUFFIXES:
        raise OptionsError(f"{path}: the phase table must end in {', '.join(TABLE_SUFFIXES)}")
    frame = pd.DataFrame(list(rows), columns=list(COLUMNS))

    def write(target: Path) -> None:
        if path.suffix == ".csv":
            frame.to_csv(target, index=False)
        elif path.suffix == ".json":
            records = frame.astype(object).where(frame.notna(), None).to_dict("records")
            target.write_text(json.dumps(records, indent=1))
        else:
            frame.to_parquet(target, index=False)

    write_atomically(path, write)
    return path


def read_table(path: Path) -> dict[str, dict[str, Any]]:
    """Read a phase table written by `write_table` (or by hand: trial, contact, settled, loss)."""
    if path.suffix not in TABLE_SUFFIXES:
        raise OptionsError(f"{path}: a baseline must be a .csv, .json or .parquet phase table")
    try:
        if path.suffix == ".csv":
            frame = pd.read_csv(path)
        elif path.suffix == ".json":
            frame = pd.DataFrame(json.loads(path.read_text()))
        else:
            frame = pd.read_parquet(path)
    except (OSError, ValueError) as exc:
        raise OptionsError(f"{path}: cannot read the baseline ({exc})") from None
    if "trial" not in frame.columns:
        raise OptionsError(
            f"{path}: the baseline has no 'trial' column (columns: {', '.join(frame.columns)})"
        )
    table: dict[str, dict[str, Any]] = {}
    for record in frame.to_dict("records"):
        row = {str(k): (None if isinstance(v, float) and math.isnan(v) else v) for k, v in record.items()}
        table[str(row["trial"])] = row
    return table


def check(row: Mapping[str, Any], *, min_confidence: float) -> list[str]:
    """Return what is wrong with one trial's phases: no contact, phases out of order, low confidence."""
    problems = []
    if row["status"] not in (OK, LOW_CONFIDENCE):  # a low confidence is said with its number below
        problems.append(f"status {row['status']}")
    times = [row[name] for name in BOUNDARIES if row.get(name) is not None]
    if any(b <= a for a, b in pairwise(times)):
        found = ", ".join(f"{name} {row[name]:.3f} s" for name in BOUNDARIES if row.get(name) is not None)
        problems.append(f"phases out of order ({found})")
    if row["confidence"] < min_confidence:
        problems.append(f"confidence {row['confidence']:.2f} < {min_confidence:.2f}")
    return problems


def compare(row: Mapping[str, Any], base: Mapping[str, Any] | None, *, tolerance: float) -> list[str]:
    """Return how a trial's boundaries drifted from its baseline row, beyond `tolerance` seconds."""
    if base is None:
        return []
    problems = []
    if "status" in base and base["status"] is not None and base["status"] != row["status"]:
        problems.append(f"status {row['status']}, baseline {base['status']}")
    for name in BOUNDARIES:
        now, then = row.get(name), base.get(name)
        if now is None and then is None:
            continue
        if now is None or then is None:
            problems.append(f"{name} {_fmt(now)}, baseline {_fmt(then)}")
        elif abs(now - float(then)) > tolerance:
            problems.append(
                f"{name} drifted {now - float(then):+.3f} s ({float(then):.3f} -> {now:.3f} s; "
                f"tolerance {tolerance:.3f} s)"
            )
    return problems


@dataclass
class Verdicts:
    """The gate's judgement of a run: each trial's problems, and the trials a baseline lacks or has more."""

    results: list[tuple[dict[str, Any], list[str]]] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)  # in the baseline, not among the inputs
    new: list[str] = field(default_factory=list)  # among the inputs, not in the baseline

    @property
    def bad(self) -> int:
        """Return the number of trials with problems."""
        return sum(1 for _, problems in self.results if problems)

    @property
    def ok(self) -> bool:
        """Return True when the gate passes: no trial with problems, none missing."""
        return not self.bad and not self.missing


def judge(
    rows: Sequence[dict[str, Any]], *, checks: bool, min_confidence: float = 0.5,
    baseline: Mapping[str, Mapping[str, Any]] | None = None, tolerance: float = 0.02,
) -> Verdicts:  # fmt: skip
    """Judge segmentation rows: with `checks`, each row's own problems; with a baseline, their drift."""
    verdicts = Verdicts()
    for row in rows:
        problems = check(row, min_confidence=min_confidence) if checks else []
        if baseline is not None:
            problems += compare(row, baseline.get(str(row["trial"])), tolerance=tolerance)
        verdicts.results.append((row, problems))
    if baseline is not None:
        ids = {str(r["trial"]) for r in rows}
        verdicts.missing = sorted(set(baseline) - ids)
        verdicts.new = sorted(ids - set(baseline))
    return verdicts


def parse_params(pairs: Sequence[str]) -> dict[str, Any]:
    """Parse segmenter parameters KEY=VALUE,… into numbers (or booleans), naming a bad one."""
    from ftlog.core.pairs import parse_pairs  # noqa: PLC0415

    params: dict[str, Any] = {}
    for key, value in parse_pairs(tuple(pairs), "--param").items():
        text = str(value).strip().lower()
        if text in ("true", "false"):
            params[key] = text == "true"
            continue
        try:
            params[key] = int(text) if text.lstrip("+-").isdigit() else float(text)
        except ValueError:
            raise OptionsError(f"--param {key}={value}: the value must be a number") from None
    return params


def _fmt(value: float | None) -> str:
    return "none" if value is None else f"{value:.3f} s"


def write_junit(results: Sequence[tuple[Mapping[str, Any], list[str]]], path: Path, *, name: str) -> Path:
    """Write one JUnit test case per trial (a failure lists its problems), atomically."""
    failures = sum(1 for _, problems in results if problems)
    suite = ET.Element("testsuite", name=name, tests=str(len(results)), failures=str(failures), errors="0")
    for row, problems in results:
        case = ET.SubElement(suite, "testcase", classname=name, name=str(row["trial"]))
        boundaries = ", ".join(f"{k}={_fmt(row.get(k))}" for k in BOUNDARIES)
        ET.SubElement(
            case, "system-out"
        ).text = f"{row['status']}; {boundaries}; confidence {row['confidence']:.2f}"
        if problems:
            ET.SubElement(case, "failure", message="; ".join(problems)).text = "\n".join(problems)
    root = ET.Element("testsuites")
    root.append(suite)
    write_atomically(
        path, lambda target: ET.ElementTree(root).write(target, encoding="utf-8", xml_declaration=True)
    )
    return path


__all__ = [
    "TABLE_SUFFIXES",
    "Verdicts",
    "check",
    "compare",
    "judge",
    "parse_params",
    "read_table",
    "write_junit",
    "write_table",
]
