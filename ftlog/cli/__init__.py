"""The `ftlog` command line: parse, call one library function, print; FtlogError -> one line, exit code.

Each command lives in a module of this package and is registered here by name; the library
modules a command needs (Rerun, MuJoCo, scikit-learn, …) are imported inside it, so the
command line starts at once.
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Sequence

import click

from ftlog import __version__
from ftlog.cli import convert, learn, live, policy, segment, store, tools, view
from ftlog.cli.common import err, say_error, state
from ftlog.errors import FtlogError


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="ftlog")
@click.option("--debug", is_flag=True, help="Show tracebacks instead of one-line errors.")
def app(debug: bool) -> None:
    """Force/torque recordings of robot contact tasks: convert, inspect, analyse."""
    state["debug"] = debug
    state["quiet"] = False  # a command sets it (convert -q); never carried from one run to the next


COMMANDS: tuple[click.Command, ...] = (
    convert.convert_command,
    convert.info_command,
    view.view_command,
    live.record_command,
    segment.segment_command,
    learn.label_command,
    learn.train_command,
    learn.predict_command,
    learn.experiment_group,
    policy.policy_command,
    tools.simulate_command,
    tools.replay_command,
    tools.export_command,
    store.repair_command,
)
for _command in COMMANDS:
    app.add_command(_command)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (0 ok, 1 bad input, 2 usage)."""
    try:
        code = app.main(
            args=list(argv) if argv is not None else None, prog_name="ftlog", standalone_mode=False
        )
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except click.Abort:
        err.print("aborted")
        return 130
    except FtlogError as exc:
        if state["debug"]:
            traceback.print_exc()
        say_error(exc)
        return exc.exit_code
    except Exception as exc:
        if not isinstance(exc, _storage_errors()):
            raise
        if state["debug"]:
            traceback.print_exc()
        said = " ".join(str(exc).split())
        say_error(
            f"the object store failed ({type(exc).__name__}: {said}); check it is up, "
            "its --storage-option endpoint_url=… and the credentials, then run the command again"
        )
        return 1
    return code if isinstance(code, int) else 0


def _storage_errors() -> tuple[type[Exception], ...]:
    """Return an object store's exceptions when one was used in this run (nothing loaded: none)."""
    remote = sys.modules.get("ftlog.store.remote")
    if remote is None:
        return ()
    found = remote.storage_errors()
    return tuple(e for e in found if e is not OSError)  # a local OSError is a bug or said by its code


def run() -> None:
    """Entry point of the `ftlog` script and `python -m ftlog`."""
    sys.exit(main())


__all__ = ["COMMANDS", "app", "main", "run"]
