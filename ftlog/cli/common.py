"""What every command shares: the consoles, the reader options (converters.options), the progress bar."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import click
from rich.console import Console

from ftlog.converters.options import READER_OPTIONS, ReaderOption
from ftlog.core.names import without_userinfo
from ftlog.errors import FtlogError, OptionsError
from ftlog.inputs.spec import ReadSpec

if TYPE_CHECKING:
    from rich.progress import Progress

F = TypeVar("F", bound=Callable[..., Any])
state = {"debug": False, "quiet": False}
# Off a terminal (pipes, CI logs) tables get a fixed, wide width instead of rich's 80 columns.
_WIDTH = None if sys.stdout.isatty() else 140
console = Console(highlight=False, soft_wrap=True, width=_WIDTH)
err = Console(stderr=True, highlight=False, soft_wrap=True, width=_WIDTH)


def safe_text(text: object) -> str:
    """Return text fit for a terminal: control and escape bytes, and undecodable file-name bytes, escaped."""
    out = []
    for char in without_userinfo(str(text)):
        if 0xDC80 <= ord(char) <= 0xDCFF:  # a file-name byte that is no UTF-8 (surrogateescape)
            out.append(f"\\x{ord(char) - 0xDC00:02x}")
        elif char in "\n\t" or char.isprintable():
            out.append(char)
        else:
            out.append(repr(char)[1:-1])
    return "".join(out)


def say_error(message: object) -> None:
    """Print `ftlog: error: MESSAGE` as one line, whatever the message holds (a newline in a file name)."""
    say("ftlog: error: " + str(message).replace("\r", "\\r").replace("\n", "\\n"))


def say(message: object) -> None:
    """Print one line on stderr, made safe for the terminal (notes are left out with -q)."""
    text = safe_text(message)
    if state["quiet"] and text.startswith("note:") and "WARNING" not in text:
        return  # -q drops progress and chatter, never a WARNING
    err.print(text, markup=False, highlight=False)


def _click_option(option: ReaderOption) -> Callable[[F], F]:
    """Return the click option of one reader option's declaration."""
    kinds: dict[str, dict[str, Any]] = {
        "text": {},
        "positive": {"type": click.FloatRange(min=0, min_open=True)},
        "file": {"type": click.Path(exists=True, dir_okay=False, path_type=Path)},
        "choice": {"type": click.Choice(list(option.choices))},
        "many": {"multiple": True},
        "flag": {"is_flag": True, "default": None},
    }
    extra: dict[str, Any] = {"metavar": option.metavar} if option.metavar else {}
    return click.option(option.flag, option.param, help=option.help, **kinds[option.kind], **extra)


def reader_options(command: F) -> F:
    """Add the options that say how to read inputs (every command that reads inputs takes them)."""
    for option in reversed(READER_OPTIONS):
        command = _click_option(option)(command)
    return command


class Location(click.ParamType):  # type: ignore[type-arg]
    """A local path (checked as click.Path checks it), or an object store's URL (s3://…) kept as text."""

    name = "path"

    def __init__(self, **path: Any) -> None:  # noqa: ANN401 - click.Path's keywords
        self.path = click.Path(path_type=Path, **path)

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:  # noqa: ANN401
        """Return a URL as it is, a path as click.Path returns it."""
        from ftlog.store.remote import is_url  # noqa: PLC0415

        if isinstance(value, str) and is_url(value):
            return value
        return self.path.convert(value, param, ctx)


def _set_storage(_ctx: click.Context, _param: click.Parameter, values: tuple[str, ...]) -> None:
    from ftlog.store.remote import set_storage_options  # noqa: PLC0415

    options = {}
    for value in values:
        key, sep, text = value.partition("=")
        if not sep or not key.strip():
            raise click.BadParameter(f"{value!r}: give KEY=VALUE (e.g. endpoint_url=http://127.0.0.1:8333)")
        options[key.strip()] = _storage_value(key.strip(), text.strip())
    set_storage_options(options)


BOOLEANS = {"true": True, "yes": True, "1": True, "false": False, "no": False, "0": False}


def _storage_value(key: str, text: str) -> object:
    """Return a --storage-option's value as the filesystem takes it, or refuse it in one line."""
    import json  # noqa: PLC0415
    import urllib.parse  # noqa: PLC0415

    if key == "endpoint_url":
        parsed = urllib.parse.urlparse(text)
        if parsed.scheme not in ("http", "https") or not parsed.hostname:
            raise click.BadParameter(f"endpoint_url={text!r}: give the server's URL, http(s)://HOST:PORT")
        return text
    if key.endswith("_kwargs"):  # client_kwargs, config_kwargs: a JSON object
        try:
            parsed_json = json.loads(text)
        except ValueError:
            parsed_json = None
        if not isinstance(parsed_json, dict):
            example = '{"region_name": "x"}'
            raise click.BadParameter(f"{key}={text!r}: give a JSON object, e.g. {key}='{example}'")
        return parsed_json
    if key in ("anon", "use_ssl", "requester_pays", "version_aware", "asynchronous"):
        if text.lower() not in BOOLEANS:
            raise click.BadParameter(f"{key}={text!r}: give true or false")
        return BOOLEANS[text.lower()]
    return text


def storage_options(command: F) -> F:
    """Add --storage-option KEY=VALUE: options of the object store behind s3://… paths."""
    return click.option(
        "--storage-option", "storage", multiple=True, metavar="KEY=VALUE", expose_value=False,
        callback=_set_storage, is_eager=True,
        help="An option of the object store for s3://… paths (endpoint_url=…, key=…, secret=…); repeatable. "
        "By default AWS_ACCESS_KEY_ID, AWS_SECRET_ACCESS_KEY, AWS_ENDPOINT_URL and AWS_REGION are used.",
    )(command)  # fmt: skip


def _tls_option(name: str, what: str) -> Callable[[F], F]:
    def keep(ctx: click.Context, _param: click.Parameter, value: str | None) -> None:
        ctx.meta[f"tls_{name}"] = value
        from ftlog.batch.cluster import set_tls  # noqa: PLC0415 - light: distributed loads only when used

        set_tls(**{k.removeprefix("tls_"): v for k, v in ctx.meta.items() if k.startswith("tls_")})

    return click.option(
        f"--tls-{name}", metavar="FILE", default=None, expose_value=False, callback=keep,
        type=click.Path(exists=True, dir_okay=False), help=f"--scheduler over TLS: {what}.",
    )  # fmt: skip


def engine_options(command: F) -> F:
    """Add --scheduler and --cluster: run the command's tasks on a Dask cluster, not this machine's pool.

    --cluster local:N starts its own cluster over TLS with certificates made for the run; for
    --scheduler, --tls-ca/--tls-cert/--tls-key (or Dask's distributed.comm.tls config) give TLS.
    """
    for name, what in (("key", "this client's private key"), ("cert", "this client's certificate"),
                       ("ca", "the CA that signed the scheduler's certificate")):  # fmt: skip
        command = _tls_option(name, what)(command)
    command = click.option(
        "--cluster", metavar="local:N", default=None,
        help="Run the tasks on a new Dask cluster of N worker processes on this machine.",
    )(command)  # fmt: skip
    return click.option(
        "--scheduler", metavar="tcp://HOST:PORT", default=None,
        help="Run the tasks on an existing Dask cluster, by its scheduler's address (ftlog[cluster]).",
    )(command)  # fmt: skip


def read_spec(kwargs: dict[str, Any]) -> ReadSpec:
    """Pop the parsed reader options out of a command's keyword arguments; return how to read."""
    values: dict[str, Any] = {}
    for option in READER_OPTIONS:
        raw = kwargs.pop(option.param, None)
        try:
            values[option.keyword] = option.value(raw)
        except OptionsError:
            raise
        except FtlogError as exc:  # a value that does not parse is a usage error (exit 2)
            raise OptionsError(f"{option.flag}: {exc}") from None
    return ReadSpec.from_values(values)


def progress_bar() -> Progress:
    """Return the progress bar of the batch commands (on stderr, only on a terminal, not with -q)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn  # noqa: PLC0415

    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rate]}"),
        TimeElapsedColumn(),
    )
    return Progress(*columns, console=err, transient=True, disable=state["quiet"] or not err.is_terminal)


def rate_of(done: float, seconds: float, unit: str) -> str:
    """Return a rate for the progress bar: '1.2 M messages/s'."""
    if seconds <= 0 or done <= 0:
        return ""
    per = done / seconds
    return f"{per / 1e6:.2f} M {unit}/s" if per >= 1e5 else f"{per:,.0f} {unit}/s"


__all__ = [
    "Location",
    "console",
    "engine_options",
    "err",
    "progress_bar",
    "rate_of",
    "read_spec",
    "reader_options",
    "safe_text",
    "say",
    "say_error",
    "state",
    "storage_options",
]
