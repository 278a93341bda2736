"""`ftlog label` as a library call: every trial of a dataset labelled in place, one task per trial."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

from ftlog.analysis.labels import label_file
from ftlog.batch.engine import run_all
from ftlog.errors import OptionsError
from ftlog.store.location import open_dataset


@dataclass
class Labelled:
    """What labelling a dataset did: the index rows rewritten and the trials that could not be."""

    rows: list[dict[str, Any]] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)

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
    failures are an OptionsError naming the first.
    """
    dataset = open_dataset(location)
    rows = dataset.index().to_pylist()
    task = partial(label_file, str(dataset.root), theta_l=theta_l)
    results = list(run_all(task, rows, lambda row, why: f"{row['id']}: {why}", jobs=1, executor=executor))
    done = Labelled(
        rows=[r for r in results if isinstance(r, dict)], failed=[r for r in results if isinstance(r, str)]
    )
    dataset.update_index(done.rows)  # the files rewritten, listed as they now are
    if done.failed:
        raise OptionsError(
            f"{len(done.failed)} of {len(rows)} trials not labelled, first: {done.failed[0]}"
            + (f" ({len(done.rows)} labelled)" if done.rows else "")
        )
    return done


__all__ = ["Labelled", "label_dataset"]
