"""The batch commands on a real Dask cluster: the same files as the local pool, faults survived."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pyarrow.parquet as pq
import pytest

import ftlog
from ftlog.batch.cluster import results_in_order
from ftlog.batch.conversion import convert
from ftlog.batch.segmentation import Settings, run, units_of
from ftlog.store.dataset import INDEX

from ..bags import push, write_ros1

distributed = pytest.importorskip("distributed")
pytestmark = pytest.mark.slow  # clusters of worker processes: make test and .ci/run

HEADER = "t,Fx,Fy,Fz,Mx,My,Mz\n"
BIN = Path(sys.executable).parent


def _lab(folder: Path, n: int = 12, rows: int = 400) -> Path:
    """A lab's folder: CSV exports, a ROS 1 bag, and one broken file."""
    folder.mkdir(parents=True)
    for k in range(n):
        contact = 100 + 10 * k
        lines = (f"{i / 100},{0.1 * k},0,{-30.0 if i >= contact else -0.2},0,0,0\n" for i in range(rows))
        (folder / f"push-{k:02d}.csv").write_text(HEADER + "".join(lines))
    write_ros1(folder / "robot.bag", push()[0])
    (folder / "broken.bag").write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 64)
    return folder


def _files(root: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(root.iterdir()) if p.name != INDEX}


def _index(root: Path) -> list[dict[str, object]]:
    return pq.read_table(root / INDEX).to_pylist()


@pytest.fixture(scope="module")
def client() -> Iterator[object]:
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                 dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):  # fmt: skip
        yield client


def test_convert_on_a_local_cluster_writes_the_pools_files_byte_for_byte(
    tmp_path: Path, client: object
) -> None:
    lab = _lab(tmp_path / "lab")
    pool = convert([lab], tmp_path / "pool", jobs=2)
    dask = convert([lab], tmp_path / "dask", executor=client)
    assert _files(tmp_path / "dask") == _files(tmp_path / "pool")
    assert _index(tmp_path / "dask") == _index(tmp_path / "pool")
    assert len(_index(tmp_path / "dask")) == 13  # 12 CSVs and the bag
    assert [(r.path, r.error) for r in dask.results] == [(r.path, r.error) for r in pool.results]
    (broken,) = [r for r in dask.results if r.error]
    assert "broken.bag" in broken.error
    assert "\n" not in broken.error  # the same one-line error
    for trial in ftlog.Dataset(tmp_path / "dask"):  # each file reads back as its trial
        assert len(trial) > 0


def test_segment_on_a_local_cluster_gives_the_pools_rows(tmp_path: Path, client: object) -> None:
    lab = _lab(tmp_path / "lab", n=6)
    convert([lab], tmp_path / "ds", jobs=1)
    units, _ = units_of([tmp_path / "ds"])
    local = list(run(units, Settings(), jobs=2))
    dask = list(run(units, Settings(), executor=client))
    assert [r.rows for r in dask] == [r.rows for r in local]
    assert {row["contact"] is not None for r in dask for row in r.rows} == {True}  # every push found


def test_the_experiments_features_made_on_workers_are_the_features(tmp_path: Path, client: object) -> None:
    from functools import partial

    from ftlog.analysis.experiment import feature_params, featured_input
    from ftlog.analysis.features import features
    from ftlog.inputs.read import find_inputs
    from ftlog.inputs.spec import ReadSpec
    from ftlog.sim import Protocol
    from ftlog.sim.grid import grid, run_grid

    run_grid(
        grid(shapes=(4,), angles=(0.0,), step=0.003, limit=0.003),
        tmp_path / "ds",
        protocol=Protocol(duration=10.1),
    )
    found, _ = find_inputs([tmp_path / "ds"])
    task = partial(featured_input, spec=ReadSpec(), theta_l=None)
    reduced = [f for got in results_in_order(client, task, found, lambda *_: None) for f in got]
    here = {t.meta.id: t for t in ftlog.Dataset(tmp_path / "ds")}
    assert sorted(r.meta.id for r in reduced) == sorted(here)
    params = feature_params()
    for r in reduced:
        assert r.meta.labels["t1"]  # labelled where it was read
        assert set(r.vectors) == set(params)
        for p in params:
            assert (r.vectors[p] == features(here[r.meta.id], p)).all()


def _kill_worker(pid: int) -> None:
    os.kill(pid, signal.SIGKILL)


def _slow_identity(item: int) -> int:
    time.sleep(0.05)
    return item


def _dies_on_three(item: int) -> int:
    if item == 3:
        os._exit(1)  # the worker process is gone, as a segfault or an OOM kill leaves it
    return item


def test_a_task_that_kills_every_worker_it_runs_on_is_that_items_error(client: object) -> None:
    lost: list[tuple[int, str]] = []
    got = list(results_in_order(client, _dies_on_three, range(6), lambda i, why: lost.append((i, why)) or -1))
    assert got == [0, 1, 2, -1, 4, 5]  # the others came back, in order
    assert [i for i, _ in lost] == [3]
    assert "its worker died every time it ran" in lost[0][1]


def test_a_worker_killed_mid_run_leaves_a_whole_dataset(tmp_path: Path, client: object) -> None:
    lab = _lab(tmp_path / "lab", n=60, rows=3000)
    pids = list(client.run(os.getpid).values())  # type: ignore[attr-defined]
    killed: list[int] = []

    def on_result(_: object) -> None:
        if not killed:  # after the first input came back, the others running or queued
            _kill_worker(pids[0])
            killed.append(pids[0])

    report = convert([lab], tmp_path / "ds", executor=client, on_result=on_result)
    assert killed
    assert [r.path for r in report.results if r.error] == [str(lab / "broken.bag")]  # only the broken file
    rows = _index(tmp_path / "ds")
    ids = [str(r["id"]) for r in rows]
    assert len(ids) == len(set(ids)) == 61  # no trial lost, none twice
    names = sorted(p.name for p in (tmp_path / "ds").iterdir())
    assert names == sorted([INDEX, *(str(r["file"]) for r in rows)])  # no stray or hidden file
    for trial in ftlog.Dataset(tmp_path / "ds"):
        assert len(trial) == (300 if trial.meta.id == "robot" else 3000)
    client.wait_for_workers(2, timeout=60)  # type: ignore[attr-defined] - the nanny restarted it


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A `dask scheduler` and a `dask worker` of two processes, started as a user's cluster would be."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = tmp_path_factory.mktemp("dask")
    started = []
    for name, command in (
        ("scheduler", ["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"]),
        ("worker", ["worker", address, "--nworkers", "2", "--nthreads", "1", "--host", "127.0.0.1",
                    "--no-dashboard"]),
    ):  # fmt: skip
        log = (logs / f"{name}.log").open("wb")
        started.append(subprocess.Popen([str(BIN / "dask"), *command], stdout=log, stderr=log,
                                         start_new_session=True))  # fmt: skip
    try:
        with distributed.Client(address, timeout="30s") as probe:
            probe.wait_for_workers(2, timeout=60)
        yield address
    finally:
        _stop(started)


def _stop(started: list[subprocess.Popen[bytes]]) -> None:
    """End a cluster's processes, newest first, each by its process group."""
    for process in reversed(started):
        os.killpg(process.pid, signal.SIGTERM)
    for process in started:
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)


def _ftlog(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(BIN / "ftlog"), *map(str, args)], capture_output=True, text=True, timeout=300,
                          check=False)  # fmt: skip


def test_the_commands_on_a_separately_started_scheduler(tmp_path: Path, scheduler: str) -> None:
    lab = _lab(tmp_path / "lab", n=8)
    on_pool = _ftlog("convert", lab, "-o", tmp_path / "pool", "-q")
    on_dask = _ftlog("convert", lab, "-o", tmp_path / "dask", "-q", "--scheduler", scheduler)
    assert on_dask.returncode == on_pool.returncode == 1, on_dask.stderr  # the broken bag
    assert on_dask.stderr.count("broken.bag") == 1
    assert _files(tmp_path / "dask") == _files(tmp_path / "pool")
    assert _index(tmp_path / "dask") == _index(tmp_path / "pool")
    table = tmp_path / "phases.csv"
    segmented = _ftlog("segment", tmp_path / "dask", "--scheduler", scheduler, "--out", table)
    assert segmented.returncode == 0, segmented.stderr
    assert len(table.read_text().splitlines()) == 1 + 9


def test_label_and_simulate_on_a_new_local_cluster(tmp_path: Path) -> None:
    made = _ftlog("simulate", "-o", tmp_path / "sim", "--grid", "--shapes", "4", "--angles", "0,10",
                  "--step", "4", "--limit", "4", "--duration", "1.5", "--cluster", "local:2")  # fmt: skip
    assert made.returncode == 0, made.stderr
    assert "18 trials simulated" in made.stdout
    labelled = _ftlog("label", tmp_path / "sim", "--cluster", "local:2")
    assert labelled.returncode == 0, labelled.stderr
    assert "18 trials labelled" in labelled.stdout
    rows = _index(tmp_path / "sim")
    assert all({"t1", "t2", "shape"} <= set(json.loads(str(r["labels"]))) for r in rows)
    for trial in ftlog.Dataset(tmp_path / "sim"):  # the files carry the labels the index lists
        assert trial.meta.labels["shape"] == "4"


def test_engine_options_fail_in_one_line(tmp_path: Path) -> None:
    lab = _lab(tmp_path / "lab", n=1)
    bad = _ftlog("convert", lab, "-o", tmp_path / "ds", "--cluster", "local:zero")
    assert bad.returncode == 2
    (line,) = bad.stderr.strip().splitlines()
    assert line.startswith("ftlog: error: --cluster 'local:zero': give local:N, N worker processes")
    both = _ftlog("convert", lab, "-o", tmp_path / "ds", "--cluster", "local:1", "--scheduler", "tcp://a:1")
    assert both.returncode == 2
    assert "not both" in both.stderr
    nobody = _ftlog("segment", lab, "--scheduler", f"tcp://127.0.0.1:{_free_port()}")
    assert nobody.returncode == 2
    assert len(nobody.stderr.strip().splitlines()) == 1
    assert "no Dask scheduler answered" in nobody.stderr
    assert not (tmp_path / "ds").exists()


def test_a_local_cluster_speaks_only_tls_and_serves_no_dashboard() -> None:
    """`--cluster local:N` on a shared machine: nobody without this run's certificates can join it."""
    from ftlog.batch.cluster import engine

    with engine(cluster="local:1") as client:
        address = client.scheduler.address  # type: ignore[attr-defined]
        assert address.startswith("tls://127.0.0.1:")
        http = client.scheduler_info()["services"]["dashboard"]  # type: ignore[attr-defined] - Dask's own port
        for page in ("/", "/status", "/info/main/workers.html", "/metrics", "/json/counts.json"):
            with pytest.raises(urllib.error.HTTPError, match="404"):
                urllib.request.urlopen(f"http://127.0.0.1:{http}{page}", timeout=10)
        assert client.submit(sum, [1, 2]).result() == 3  # type: ignore[attr-defined]
        for stranger in (address, address.replace("tls://", "tcp://")):  # no certificate, or no TLS
            with pytest.raises(
                (OSError, TimeoutError, ValueError, TypeError)
            ):  # TypeError: tls:// with no TLS
                distributed.Client(stranger, timeout="3s")


def _silent_server() -> tuple[socket.socket, int]:
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    return server, int(server.getsockname()[1])


def test_a_scheduler_address_where_another_server_listens_is_one_line_within_20_s(tmp_path: Path) -> None:
    """A server that accepts and never speaks Dask's protocol: the handshake hung for minutes."""
    lab = _lab(tmp_path / "lab", n=1)
    server, port = _silent_server()
    with server:
        started = time.monotonic()
        done = _ftlog("segment", lab, "--scheduler", f"tcp://127.0.0.1:{port}")
        took = time.monotonic() - started
    assert done.returncode == 2
    (line,) = done.stderr.strip().splitlines()
    assert "did not answer as a Dask scheduler within 15 s" in line
    assert took < 40  # the deadline is 15 s; a process start and a loaded machine around it


@pytest.fixture(scope="module")
def tls_scheduler(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, dict[str, Path]]]:
    """A `dask scheduler` and worker started over TLS with certificate files, as a lab would."""
    security = distributed.Security.temporary()
    folder = tmp_path_factory.mktemp("tls")
    files = {}
    for name, pem in (("ca", security.tls_ca_file), ("cert", security.tls_client_cert),
                      ("key", security.tls_client_key)):  # fmt: skip
        files[name] = folder / f"{name}.pem"
        files[name].write_text(pem)
    tls = [
        "--tls-ca-file",
        str(files["ca"]),
        "--tls-cert",
        str(files["cert"]),
        "--tls-key",
        str(files["key"]),
    ]
    port = _free_port()
    address = f"tls://127.0.0.1:{port}"
    scheduler = [
        "scheduler",
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        "--no-dashboard",
        "--protocol",
        "tls",
    ]
    worker = [
        "worker",
        address,
        "--nworkers",
        "1",
        "--nthreads",
        "1",
        "--host",
        "127.0.0.1",
        "--no-dashboard",
    ]
    started = [
        subprocess.Popen([str(BIN / "dask"), *command, *tls], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True)
        for command in (scheduler, worker)
    ]  # fmt: skip
    try:
        with distributed.Client(address, timeout="30s", security=security) as probe:
            probe.wait_for_workers(1, timeout=60)
        yield address, files
    finally:
        _stop(started)


def test_the_commands_on_a_tls_scheduler_with_the_files_given(tmp_path: Path, tls_scheduler) -> None:
    address, files = tls_scheduler
    lab = _lab(tmp_path / "lab", n=2)
    (lab / "broken.bag").unlink()
    table = tmp_path / "phases.csv"
    tls = ["--tls-ca", files["ca"], "--tls-cert", files["cert"], "--tls-key", files["key"]]
    done = _ftlog("segment", lab, "--scheduler", address, *tls, "--out", table)
    assert done.returncode == 0, done.stderr
    assert len(table.read_text().splitlines()) == 1 + 3
    refused = _ftlog("segment", lab, "--scheduler", address)  # no certificates: refused in one line
    assert refused.returncode == 2
    assert len(refused.stderr.strip().splitlines()) == 1


def test_a_scheduler_killed_mid_run_is_one_line_and_the_dataset_stays_whole(tmp_path: Path) -> None:
    lab = tmp_path / "lab"
    lab.mkdir()
    for k in range(200):
        (lab / f"p{k:03d}.csv").write_text(
            HEADER + "".join(f"{i / 100},{k},{i},-30,0,0,0\n" for i in range(2000))
        )
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    commands = (
        ["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        ["worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
    )
    started = [
        subprocess.Popen([str(BIN / "dask"), *command], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True)
        for command in commands
    ]  # fmt: skip
    try:
        with distributed.Client(address, timeout="30s") as probe:
            probe.wait_for_workers(1, timeout=60)
        out = tmp_path / "ds"
        run = subprocess.Popen([str(BIN / "ftlog"), "convert", lab, "-o", out, "-q", "--scheduler", address],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
        deadline = time.monotonic() + 120
        while not (out / INDEX).exists() and run.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)  # the first commit: the run is under way
        os.killpg(started[0].pid, signal.SIGKILL)
        killed = time.monotonic()
        _, err = run.communicate(timeout=120)
        took = time.monotonic() - killed
    finally:
        _stop(started[1:])
    if run.returncode == 0:
        pytest.skip("the convert finished before the scheduler died")
    said = (
        "ftlog: error: the Dask scheduler went away mid-run (FuturesCancelledError); what had come back is "
        "committed: start the scheduler again and run the same command, which does the rest"
    )
    assert [line for line in err.splitlines() if line.strip()] == [said]
    assert took < 30
    dataset = ftlog.Dataset(out)
    for trial in dataset:  # every row that was committed reads back as its trial
        assert trial.meta.id in dataset.ids()
