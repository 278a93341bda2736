"""`ftlog repair`: what a dataset folder holds beyond its index, mended or (with --dry-run) only said."""

from __future__ import annotations

from pathlib import Path

import click

from ftlog.cli.common import console
from ftlog.errors import OptionsError


@click.command("repair")
@click.argument("dataset", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--dry-run", is_flag=True, help="Say what repair would do; change nothing.")
def repair_command(dataset: Path, dry_run: bool) -> int:
    """Mend a dataset folder: finish commits a crash cut short, list lost trials, rebuild a damaged index.

    The file the index lists always wins: a copy of a listed trial beside it is a conflict that
    keeps both files (exit 1, for you to decide). A trial file the index does not list is listed
    when no other file claims its id; scratch of dead processes is removed. Read commands (info,
    view, segment, load) never do any of this.
    """
    from ftlog.store.dataset import Dataset  # noqa: PLC0415 - the library loads with the command
    from ftlog.store.repair import repair  # noqa: PLC0415

    if not (Dataset.is_dataset(dataset) or Dataset.is_interrupted(dataset)):
        raise OptionsError(f"{dataset} is not an ftlog dataset (no index.parquet, no trial files)")
    findings = repair(Dataset(dataset), dry_run=dry_run)
    for finding in findings:
        console.print(finding.said(dry_run=dry_run), markup=False, highlight=False, soft_wrap=True)
    conflicts = sum(f.action == "conflict" for f in findings)
    done = sum(f.action not in ("conflict", "foreign") for f in findings)
    verb = "to mend" if dry_run else "mended"
    console.print(f"{dataset}: {done} {verb}, {conflicts} conflicts left as they are", markup=False)
    return 1 if conflicts else 0


__all__ = ["repair_command"]
