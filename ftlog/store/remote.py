"""Datasets and inputs on object storage (s3://… or any fsspec URL): read in place, written without renames.

A dataset at a URL is the trial files (the same names and bytes as in a local folder) and an
index kept as fragments under `_index/`: each commit puts one new fragment (an object put is
atomic, and no name is ever reused), and a reader merges them in name order, a later row of a
trial replacing an earlier one. Nothing is renamed, so two writers, or a task run twice after a
worker died, can never lose a row; `compact` merges the fragments into one.
"""

from __future__ import annotations

import io
import os
import re
import socket
import sys
import tempfile
import time
import uuid
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal, overload

import pyarrow as pa

from ftlog.converters.bags.backends.ranged import Sparse, sparse_mcap, sparse_ros1
from ftlog.core.arrow import table_from_rows
from ftlog.core.names import without_userinfo
from ftlog.core.schema import Trial
from ftlog.errors import DatasetError, OptionsError
from ftlog.store.dataset import INDEX, INDEX_SCHEMA, SUFFIX, check_index, index_row
from ftlog.store.journal import final_rows
from ftlog.store.recovery import alive
from ftlog.store.trialfile import open_parquet, read_trial, write_parquet, write_trial

URL = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*://")
FRAGMENTS = "_index"  # the index's fragments, under the dataset's root
STAGE = "_stage"  # where tasks put their trial files before the command moves them into place
INSTALL = "pip install 'ftlog[cluster]' (s3fs)"
_options: dict[str, object] = {}  # --storage-option KEY=VALUE, for every filesystem opened


TIMEOUTS = {"connect_timeout": 5, "read_timeout": 20, "retries": {"max_attempts": 2, "mode": "standard"}}


def storage_errors() -> tuple[type[Exception], ...]:
    """Return the exceptions an object store's client raises (those of the clients loaded so far).

    s3fs turns most into OSError, but not all: a refused connection comes as botocore's own
    EndpointConnectionError. A client not imported yet cannot have raised anything.
    """
    found: list[type[Exception]] = [OSError]
    botocore = sys.modules.get("botocore.exceptions")
    if botocore is not None:
        found += [botocore.BotoCoreError, botocore.ClientError]
    aiohttp = sys.modules.get("aiohttp")
    if aiohttp is not None:
        found.append(aiohttp.ClientError)
    return tuple(found)


def is_url(path: object) -> bool:
    """Return True for a URL with a scheme (s3://bucket/key), False for a local path."""
    return isinstance(path, str) and bool(URL.match(path)) and not path.startswith("file://")


def set_storage_options(options: Mapping[str, object]) -> None:
    """Pass these options (endpoint_url=…, key=…) to every filesystem opened from now on."""
    _options.clear()
    _options.update(options)


def filesystem(url: str) -> tuple[Any, str]:
    """Return (fsspec filesystem, path within it) of a URL; credentials come from the usual environment."""
    try:
        import fsspec  # type: ignore[import-untyped]  # noqa: PLC0415 - loads only for a URL
    except ImportError:
        raise OptionsError(f"{url}: reading URLs needs fsspec: {INSTALL}") from None
    options: dict[str, Any] = dict(_options)
    if url.startswith("s3://"):
        client = {k: options.pop(k) for k in ("endpoint_url", "region_name") if k in options}
        if client:
            options["client_kwargs"] = {**options.get("client_kwargs", {}), **client}
        # an endpoint that is down or dies mid-run: a one-line error in seconds, not minutes of retries
        options["config_kwargs"] = {**TIMEOUTS, **options.get("config_kwargs", {})}
    scheme = url.split("://", 1)[0]
    key = (os.getpid(), scheme, repr(sorted(options.items())))
    try:
        if key not in _filesystems:  # per process: one made before a fork is bound to the parent's loop
            _filesystems[key] = fsspec.filesystem(scheme, skip_instance_cache=True, **options)
        fs = _filesystems[key]
        path = fs._strip_protocol(url)  # noqa: SLF001 - fsspec's own way from a URL to its path
    except (ImportError, ValueError) as exc:
        raise OptionsError(f"{url}: {exc} ({INSTALL})") from None
    return fs, str(path).rstrip("/")


_filesystems: dict[tuple[int, str, str], Any] = {}


class StoreError(DatasetError):
    """The object store refused or did not answer: no later request of the run will fare better."""


def _storage_error(url: str, exc: Exception) -> DatasetError:
    said = " ".join(str(exc).split())
    return StoreError(
        f"{without_userinfo(url)}: the object store refused ({type(exc).__name__}: {said}); "
        "check the URL and credentials"
    )


class RemoteDataset:
    """A dataset at a URL: the index merged from its fragments, trial files read in place."""

    def __init__(self, url: str) -> None:
        self.url = url.rstrip("/")
        self.fs, self.path = filesystem(self.url)
        self.root = without_userinfo(self.url)  # what messages and descriptions name
        self._tables: dict[str, pa.Table] = {}  # fragments read, by key

    def __repr__(self) -> str:
        return f"RemoteDataset({self.url!r})"

    @classmethod
    def is_dataset(cls, url: str) -> bool:
        """Return True when the URL holds a dataset (index fragments, or a copied index.parquet)."""
        fs, path = filesystem(url)
        try:
            return bool(fs.exists(f"{path}/{FRAGMENTS}") or fs.exists(f"{path}/{INDEX}"))
        except storage_errors() as exc:
            raise _storage_error(url, exc) from None

    def _fragments(self) -> list[str]:
        """Return the keys of the index's fragments in name order: one LIST, one look for a copied index."""
        try:
            try:
                names = self.fs.ls(f"{self.path}/{FRAGMENTS}", detail=False, refresh=True)
            except FileNotFoundError:
                names = []
            legacy = f"{self.path}/{INDEX}"  # a local dataset copied up as it is
            first = [legacy] if self.fs.exists(legacy) else []
        except storage_errors() as exc:
            raise _storage_error(self.url, exc) from None
        return first + sorted(str(n) for n in names if str(n).endswith(SUFFIX))

    def _read(self, key: str) -> pa.Table:
        """Return one fragment in the index's schema, read once: no fragment is ever rewritten."""
        if key in self._tables:
            return self._tables[key]
        try:
            table = open_parquet(pa.BufferReader(self.fs.cat_file(key)), f"{self.url}: {key}").read()
        except FileNotFoundError:
            raise DatasetError(f"{self.url}: {key} is gone (compacted while read?); read again") from None
        except (pa.ArrowException, OSError) as exc:
            raise DatasetError(f"{self.url}: {key} is not a readable index fragment ({exc})") from None
        for name in [c for c in INDEX_SCHEMA.names if c not in table.column_names]:  # an older ftlog's
            table = table.append_column(name, pa.nulls(table.num_rows, INDEX_SCHEMA.field(name).type))
        table = table.select(INDEX_SCHEMA.names).cast(INDEX_SCHEMA)
        if not key.endswith(f"/{INDEX}"):  # a copied index.parquet may be replaced: read it each time
            self._tables[key] = table
        return table

    def index(self, columns: Sequence[str] | None = None, rows: int | None = None) -> pa.Table:
        """Return the index: every fragment, in order, the last row of each trial kept, sorted by id."""
        wanted = None if columns is None else [c for c in INDEX_SCHEMA.names if c in {"id", "file", *columns}]
        tables = [self._read(key) for key in self._fragments()]
        if not tables:
            merged = table_from_rows([], INDEX_SCHEMA)
        else:
            merged = pa.concat_tables(tables)
            ids = merged.column("id").to_pylist()
            last = {trial_id: i for i, trial_id in enumerate(ids)}  # a later fragment's row wins
            order = sorted(last, key=str)
            merged = merged.take(pa.array([last[i] for i in order], pa.int64()))
        check_index(merged, self.url, f"`ftlog repair` cannot mend an index at a URL: check {FRAGMENTS}/")
        if rows is not None:
            merged = merged.slice(0, rows)
        return merged.select(wanted) if wanted is not None else merged

    def ids(self) -> list[str]:
        """Return the trial ids in index order."""
        return [str(v) for v in self.index(columns=("id",)).column("id").to_pylist()]

    def __len__(self) -> int:
        return len(self.ids())

    def file_path(self, file: str) -> str:
        """Return the key of a trial file the index names, refusing one outside the dataset."""
        if Path(file).name != file or file in {"", ".", "..", INDEX} or not file.endswith(SUFFIX):
            raise DatasetError(f"{self.url}: the index names {file!r}, not a trial file inside the dataset")
        return f"{self.path}/{file}"

    def read_rows(self, rows: Iterable[dict[str, Any]]) -> Iterator[Trial]:
        """Yield the trials some index rows name, each read from its object."""
        for row in rows:
            yield self._trial(str(row["id"]), str(row["file"]))

    def __iter__(self) -> Iterator[Trial]:
        return self.read_rows(self.index(columns=("id", "file")).to_pylist())

    def _trial(self, trial_id: str, file: str) -> Trial:
        key = self.file_path(file)
        try:
            data = self.fs.cat_file(key)
        except FileNotFoundError:
            raise DatasetError(f"{self.url}: the index lists {file!r}, which is not there") from None
        trial = read_trial_bytes(data, f"{self.url}/{file}")
        if trial.meta.id != trial_id:
            raise DatasetError(
                f"{self.url}: the index says {file!r} holds trial {trial_id!r}, not {trial.meta.id!r}"
            )
        return trial

    def update_index(self, rows: Sequence[dict[str, Any]]) -> None:
        """Commit rows: put them as one new index fragment (a name no one else will use)."""
        if not rows:
            return
        self._put_fragment(
            table_from_rows(list(rows), INDEX_SCHEMA), f"{time.time_ns():020d}-{uuid.uuid4().hex}"
        )

    def _put_fragment(self, table: pa.Table, name: str) -> None:
        sink = io.BytesIO()
        write_parquet(table, sink, compression="zstd")
        try:
            self.fs.pipe_file(f"{self.path}/{FRAGMENTS}/{name}{SUFFIX}", sink.getvalue())
        except storage_errors() as exc:
            raise _storage_error(self.url, exc) from None

    def compact(self) -> int:
        """Merge the index's fragments into one and delete those merged; return how many were merged.

        The merged fragment sorts right after the newest one it holds, so a fragment another
        writer puts meanwhile still sorts after it and wins, and is not deleted.
        """
        keys = self._fragments()
        if len(keys) < 2:  # one fragment is compact already
            return len(keys)
        merged = self.index()
        newest = Path(keys[-1]).name.removesuffix(SUFFIX)
        self._put_fragment(merged, f"{newest}~{uuid.uuid4().hex[:8]}")
        self.fs.rm(keys)
        return len(keys)

    def commit(self, staged: Sequence[tuple[str, dict[str, Any]]]) -> list[dict[str, Any]]:
        """Copy staged (key, row) pairs to their final keys, then put their rows; return the rows committed.

        A trial the index lists keeps its file; another gets a name no row and no object holds.
        """
        listed = {str(r["id"]): str(r["file"]) for r in self.index(columns=("file",)).to_pylist()}
        keys = {str(row["id"]): key for key, row in staged}
        rows = final_rows(
            [row for _, row in staged], listed, lambda name: bool(self.fs.exists(self.file_path(name)))
        )
        try:
            for row in rows:  # a copy inside the store, then the staged one removed
                key = keys[str(row["id"])]
                self.fs.copy(key, self.file_path(str(row["file"])))
                self.fs.rm_file(key)
        except storage_errors() as exc:
            raise _storage_error(self.url, exc) from None
        self.update_index(rows)
        return rows

    def rewrite(self, trial: Trial, file: str) -> dict[str, Any]:
        """Put a listed trial again over the file the index names for it (one put); return its new row."""
        with tempfile.TemporaryDirectory(prefix="ftlog-remote-") as scratch:
            write_trial(trial, Path(scratch) / file)
            self.put_file(Path(scratch) / file, self.file_path(file))
        return index_row(trial, file)

    def remove_stale_stages(self) -> list[str]:
        """Remove the stage prefixes that runs of this machine left when killed; return their names.

        A stage is named HOST-PID-…: only this host can tell whether its process still runs, so
        another machine's stages are left alone whatever their age.
        """
        host = run_host()
        try:
            listed = self.fs.ls(f"{self.path}/{STAGE}", detail=False, refresh=True)
        except FileNotFoundError:
            return []
        except storage_errors() as exc:
            raise _storage_error(self.url, exc) from None
        removed = []
        for name in (str(n).rstrip("/").rsplit("/", 1)[-1] for n in listed):
            match = re.match(rf"^{re.escape(host)}-(\d+)-", name)
            if match is not None and not alive(int(match[1])):
                try:
                    self.fs.rm(f"{self.path}/{STAGE}/{name}", recursive=True)
                except FileNotFoundError:
                    continue
                removed.append(name)
        return removed

    def put_file(self, local: Path, key: str) -> None:
        """Upload a local file to a key of this dataset's store (one put: whole or not at all)."""
        try:
            self.fs.put_file(str(local), key)
        except storage_errors() as exc:
            raise _storage_error(self.url, exc) from None


def run_host() -> str:
    """Return this machine's name as a stage prefix takes it (letters, digits, dots and dashes)."""
    return re.sub(r"[^A-Za-z0-9.-]+", "_", socket.gethostname()) or "host"


def read_trial_bytes(data: bytes, name: str) -> Trial:
    """Read one trial from the bytes of its Parquet file (`name`, its URL, for messages)."""
    try:
        return read_trial(name, data)
    except DatasetError as exc:  # a Path of the URL reads s3:/…: the message names the URL itself
        raise DatasetError(str(exc).replace(str(Path(name)), name)) from None


@overload
def list_inputs(url: str) -> list[str]: ...
@overload
def list_inputs(url: str, *, with_keys: Literal[True]) -> tuple[list[str], list[str]]: ...
def list_inputs(url: str, *, with_keys: bool = False) -> list[str] | tuple[list[str], list[str]]:
    """Return the URLs of the recordings under a URL: files a converter claims, ROS 2 bag folders whole.

    `with_keys` adds the URL of every object around them (under the URL, or beside the one file
    it names), where their sidecars are looked for.
    """
    from ftlog.converters import registry  # noqa: PLC0415

    fs, path = filesystem(url)
    scheme = url.split("://", 1)[0]
    try:
        if fs.isfile(path):
            folder = path.rsplit("/", 1)[0]
            around = [str(k) for k in fs.ls(folder, detail=False)] if with_keys and "/" in path else []
            return ([url], [f"{scheme}://{k}" for k in around]) if with_keys else [url]
        keys = sorted(str(k) for k in fs.find(path))
    except storage_errors() as exc:
        raise _storage_error(url, exc) from None
    bags = sorted({k.rsplit("/", 1)[0] for k in keys if k.endswith("/metadata.yaml")})
    inside = tuple(f"{b}/" for b in bags)
    files = [k for k in keys if not k.startswith(inside) and registry.claims(Path(k))]
    found = [f"{scheme}://{k}" for k in sorted([*bags, *files])]
    return (found, [f"{scheme}://{k}" for k in keys]) if with_keys else found


RANGED = {".mcap": sparse_mcap, ".bag": sparse_ros1}  # formats whose index says where each chunk is


def download(url: str, folder: Path, *, ranged: bool = True) -> tuple[Path, list[Sparse]]:
    """Copy the object (or the folder of objects) at a URL into `folder`; return the local path.

    With `ranged`, an MCAP object is copied by ranges where that leaves out chunks ftlog cannot
    use (see ftlog.converters.bags.backends.ranged); the list says what each such copy fetched.
    """
    fs, path = filesystem(url)
    local = folder / Path(path).name
    sparse: list[Sparse] = []
    try:
        keys = [path] if fs.isfile(path) else sorted(str(k) for k in fs.find(path))
    except storage_errors() as exc:
        raise _storage_error(url, exc) from None
    if not keys:
        raise DatasetError(f"{url}: no such object")
    try:
        for key in keys:
            target = local if key == path else local / key[len(path) + 1 :]
            target.parent.mkdir(parents=True, exist_ok=True)
            sparse_copy = (
                {".mcap": sparse_mcap, ".bag": sparse_ros1}.get(Path(key).suffix) if ranged else None
            )
            copy = sparse_copy(fs, key, target) if sparse_copy is not None else None
            if copy is not None:
                sparse.append(copy)
            else:
                fs.get_file(key, str(target))
    except FileNotFoundError:
        raise DatasetError(f"{url}: no such object") from None
    except storage_errors() as exc:
        raise _storage_error(url, exc) from None
    return local, sparse


__all__ = ["RemoteDataset", "download", "filesystem", "is_url", "list_inputs", "read_trial_bytes"]
__all__ += ["StoreError", "set_storage_options", "storage_errors"]
