"""`ftlog label` as a library call: every trial of a dataset labelled in place, one task per trial."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

from ftlog.analysis.labels import Passed, label_file
from ftlog.batch.engine import run_all
from ftlog.core.vocab import counted
from ftlog.errors import OptionsError
from ftlog.store.location import open_dataset


@dataclass
class Labelled:
    """What labelling a dataset did: the index rows rewritten and the trials that could not be."""

    rows: list[dict[str, Any]] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    passed: list[Passed] = field(default_factory=list)  # nothing to label from: left as they were

    def counts(self) -> dict[str, dict[str, int]]:
        """Return how many trials got each value of each label, by label name."""
        counts: dict[str, dict[str, int]] = {}
        for row in self.rows:
            for name, value in json.loads(row["labels"] or "{}").items():
                counts.setdefault(name, {}).setdefault(str(value), 0)
                counts[name][str(value)] += 1
        return counts


def label_dataset(
    location: Path | str, *, theta_l: float | None = None, executor: object | None = None
) -> Labelled:
    """Label every trial of the dataset at `location` in place: T1 and T2 from the pose, and the shape.

    One task per trial, in this process or on `executor` (a Dask cluster whose workers see the
    dataset). The labelled trials are listed in the index even when others fail; then the
    failures are an OptionsError naming the first. A trial without pose and offset is passed
    over (`passed`), as it is: said, not an error, unless no trial could be labelled.
    """
    dataset = open_dataset(location)
    rows = dataset.index().to_pylist()
    task = partial(label_file, str(dataset.root), theta_l=theta_l)
    results = list(run_all(task, rows, lambda row, why: f"{row['id']}: {why}", jobs=1, executor=executor))
    done = Labelled(
        rows=[r for r in results if isinstance(r, dict)],
        failed=[r for r in results if isinstance(r, str)],
        passed=[r for r in results if isinstance(r, Passed)],
    )
    dataset.update_index(done.rows)  # the files rewritten, listed as they now are
    if not done.rows and done.passed and not done.failed:
        raise OptionsError(f"not one of {counted(len(rows), 'trial')} has a pose or an offset to label from")
    if done.failed:
        raise OptionsError(
            f"{len(done.failed)} of {len(rows)} trials not labelled, first: {done.failed[0]}"
            + (f" ({len(done.rows)} labelled)" if done.rows else "")
        )
    return done


__all__ = ["Labelled", "label_dataset"]
