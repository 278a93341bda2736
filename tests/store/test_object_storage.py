"""Recordings and datasets on a real S3 server (SeaweedFS): the same bytes as a local folder, no rename."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import ftlog
from ftlog.converters.bags.backends.ranged import sparse_mcap, sparse_ros1
from ftlog.store.dataset import INDEX
from ftlog.store.remote import FRAGMENTS, RemoteDataset

from .. import bags
from ..s3server import seaweed

s3fs = pytest.importorskip("s3fs")
pytestmark = pytest.mark.slow  # a SeaweedFS server and whole processes: make test and .ci/run

HEADER = "t,Fx,Fy,Fz,Mx,My,Mz\n"
BIN = Path(sys.executable).parent
WRENCH = "geometry_msgs/msg/WrenchStamped"
IMAGE = "sensor_msgs/msg/Image"


def _lab(folder: Path, n: int, first: int = 0) -> Path:
    folder.mkdir(parents=True)
    for k in range(first, first + n):
        lines = (f"{i / 100},{0.01 * k},0,{-30.0 if i > 80 + k else -0.1},0,0,0\n" for i in range(300))
        (folder / f"push-{k:03d}.csv").write_text(HEADER + "".join(lines))
    return folder


def _ftlog(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(BIN / "ftlog"), *map(str, args)], capture_output=True, text=True, timeout=300,
                          check=False, env=os.environ.copy())  # fmt: skip


def _bucket() -> str:
    return f"s3://ftlog/{uuid.uuid4().hex[:10]}"


def _keys(url: str) -> list[str]:
    fs = s3fs.S3FileSystem(skip_instance_cache=True)
    root = url.removeprefix("s3://")
    return sorted(str(k).removeprefix(root + "/") for k in fs.find(root))


@pytest.mark.usefixtures("s3")
def test_a_dataset_on_s3_holds_the_local_folders_bytes_and_rows(tmp_path: Path) -> None:
    lab = _lab(tmp_path / "lab", 6)
    url = _bucket()
    local = _ftlog("convert", lab, "-o", tmp_path / "local", "-q")
    remote = _ftlog("convert", lab, "-o", url, "-q")
    assert remote.returncode == local.returncode == 0, remote.stderr
    assert f"written to {url}" in remote.stdout
    fs = s3fs.S3FileSystem(skip_instance_cache=True)
    files = sorted(p for p in (tmp_path / "local").iterdir() if p.name != INDEX)
    assert len(files) == 6
    for path in files:  # byte for byte
        assert fs.cat_file(f"{url.removeprefix('s3://')}/{path.name}") == path.read_bytes()
    assert RemoteDataset(url).index().to_pylist() == pq.read_table(tmp_path / "local" / INDEX).to_pylist()
    keys = _keys(url)  # the trial files and index fragments, nothing staged left over
    assert [k for k in keys if not k.startswith(f"{FRAGMENTS}/")] == [p.name for p in files]
    shown = _ftlog("info", url)
    assert shown.returncode == 0, shown.stderr
    assert f"dataset {url}: 6 trials" in shown.stdout
    loaded = ftlog.load(url)
    assert [t.meta.id for t in loaded] == [t.meta.id for t in ftlog.load(tmp_path / "local")]


@pytest.mark.usefixtures("s3")
def test_recordings_on_s3_convert_on_a_cluster_into_s3(tmp_path: Path) -> None:
    lab = _lab(tmp_path / "lab", 5)
    inputs = _bucket()
    fs = s3fs.S3FileSystem(skip_instance_cache=True)
    fs.put(f"{lab}/", inputs.removeprefix("s3://") + "/", recursive=True)
    out = _bucket()
    done = _ftlog("convert", inputs, "-o", out, "-q", "--cluster", "local:2")
    assert done.returncode == 0, done.stderr
    trials = ftlog.load(out)
    assert len(trials) == 5
    assert {t.meta.source.file for t in trials} == {f"{inputs}/push-{k:03d}.csv" for k in range(5)}
    here = {t.meta.id: t for t in ftlog.load(lab)}
    for trial in trials:  # the samples are the local file's
        assert (trial["Fz"] == here[trial.meta.id]["Fz"]).all()


@pytest.mark.usefixtures("s3")
def test_two_writers_at_once_lose_nothing_and_compacting_keeps_every_row(
    tmp_path: Path, s3: dict[str, str]
) -> None:
    url = _bucket()
    first, second = _lab(tmp_path / "a", 20), _lab(tmp_path / "b", 20, first=20)
    commands = [[str(BIN / "ftlog"), "convert", str(lab), "-o", url, "-q"] for lab in (first, second)]
    runs = [subprocess.Popen(c, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for c in commands]
    for run in runs:
        _, err = run.communicate(timeout=300)
        assert run.returncode == 0, err
    dataset = RemoteDataset(url)
    ids = dataset.ids()
    assert ids == [f"push-{k:03d}" for k in range(40)]  # every trial, once
    rows = dataset.index().to_pylist()
    merged = dataset.compact()
    assert merged >= 2  # at least one fragment from each writer
    assert [k for k in _keys(url) if k.startswith(f"{FRAGMENTS}/")].__len__() == 1
    assert dataset.index().to_pylist() == rows
    again = _ftlog("convert", first, "-o", url, "-q")  # the same inputs again: replaced, not doubled
    assert again.returncode == 0, again.stderr
    assert RemoteDataset(url).ids() == ids
    assert len([k for k in _keys(url) if not k.startswith(f"{FRAGMENTS}/")]) == 40  # no stray object


@pytest.mark.usefixtures("s3")
def test_object_store_errors_are_one_line(tmp_path: Path) -> None:
    lab = _lab(tmp_path / "lab", 1)
    url = _bucket()
    assert _ftlog("convert", lab, "-o", url, "-q").returncode == 0
    env = {**os.environ, "AWS_SECRET_ACCESS_KEY": "wrong"}
    refused = subprocess.run([str(BIN / "ftlog"), "info", url], capture_output=True, text=True, env=env,
                             timeout=120, check=False)  # fmt: skip
    assert refused.returncode != 0
    (line,) = refused.stderr.strip().splitlines()
    assert "the object store refused" in line
    nothing = _ftlog("info", f"{url}-nothing")
    assert nothing.returncode == 2
    assert nothing.stderr.strip().splitlines() == [
        f"ftlog: error: {url}-nothing: no recordings ftlog reads there"
    ]
    bad = _ftlog("info", url, "--storage-option", "novalue")
    assert bad.returncode == 2
    assert "KEY=VALUE" in bad.stderr


@pytest.mark.usefixtures("s3")
def test_view_saves_a_dataset_at_a_url_as_a_recording(tmp_path: Path) -> None:
    lab = _lab(tmp_path / "lab", 2)
    url = _bucket()
    assert _ftlog("convert", lab, "-o", url, "-q").returncode == 0
    saved = _ftlog("view", url, "--save", tmp_path / "both.rrd")
    assert saved.returncode == 0, saved.stderr
    from rerun.chunk import RrdReader

    ids = sorted(r.recording_id for r in RrdReader(tmp_path / "both.rrd").recordings())
    assert ids == ["push-000", "push-001"]  # each trial read from the store, a recording


@pytest.mark.usefixtures("s3")
def test_a_worker_killed_while_writing_to_s3_leaves_a_whole_dataset(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    lab = _lab(tmp_path / "lab", 40)
    url = _bucket()
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                 dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):  # fmt: skip
        pids = list(client.run(os.getpid).values())
        killed: list[int] = []

        def on_result(_: object) -> None:
            if not killed:  # the first input is back: the others are running or queued
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])

        report = ftlog.convert([lab], url, executor=client, on_result=on_result)
    assert killed
    assert report.ok, [r.error for r in report.failed]
    dataset = RemoteDataset(url)
    assert dataset.ids() == [f"push-{k:03d}" for k in range(40)]  # none lost, none twice
    objects = [k for k in _keys(url) if not k.startswith(f"{FRAGMENTS}/")]
    assert objects == sorted(f"push-{k:03d}.parquet" for k in range(40))  # nothing staged left
    for trial in dataset:
        assert len(trial) == 300


@pytest.mark.usefixtures("s3")
def test_label_and_segment_a_dataset_in_place_on_s3(tmp_path: Path) -> None:
    url = _bucket()
    made = _ftlog("simulate", "-o", tmp_path / "sim", "--grid", "--shapes", "4", "--angles", "0",
                  "--step", "4", "--limit", "4", "--duration", "1.5")  # fmt: skip
    assert made.returncode == 0, made.stderr
    assert _ftlog("convert", tmp_path / "sim", "-o", url, "-q").returncode == 0
    labelled = _ftlog("label", url)
    assert labelled.returncode == 0, labelled.stderr
    assert "9 trials labelled" in labelled.stdout
    trials = ftlog.load(url)  # the files on the store carry the labels, as the index does
    assert {t.meta.labels["shape"] for t in trials} == {"4"}
    assert all(json.loads(str(r["labels"]))["t1"] for r in RemoteDataset(url).index().to_pylist())
    segmented = _ftlog("segment", url, "--out", tmp_path / "phases.csv")
    assert segmented.returncode == 0, segmented.stderr
    assert len((tmp_path / "phases.csv").read_text().splitlines()) == 1 + 9


def _camera_mcap(path: Path) -> Path:
    """An MCAP of a push (/ft, WrenchStamped) beside a camera (/camera, 20 Images of 400 kB)."""
    store = bags.typestore(ros1=False)
    stamps, values = bags.signal(300)
    wrench = [(int(s), store.serialize_cdr(bags.wrench(store, int(s), v, ros1=False), WRENCH))
              for s, v in zip(stamps, values, strict=True)]  # fmt: skip
    rng = np.random.default_rng(0)
    image = store.types[IMAGE]
    frames = []
    for k in range(20):
        ns = int(stamps[0]) + k * 150_000_000
        pixels = rng.integers(0, 255, 400_000, dtype=np.uint8)
        frame = image(header=bags._header(store, ns, "camera", k, ros1=False), height=400, width=1000,
                      encoding="mono8", is_bigendian=0, step=1000, data=pixels)  # fmt: skip
        frames.append((ns, store.serialize_cdr(frame, IMAGE)))
    return bags.write_mcap(path, [
        ("/ft", "cdr", WRENCH, "ros2msg", bags.ros2_schema(WRENCH), wrench),
        ("/camera", "cdr", IMAGE, "ros2msg", bags.ros2_schema(IMAGE), frames),
    ])  # fmt: skip


@pytest.mark.usefixtures("s3")
def test_an_mcap_on_s3_is_read_by_ranges_leaving_the_camera_out(tmp_path: Path) -> None:
    path = _camera_mcap(tmp_path / "push.mcap")
    url = f"{_bucket()}/push.mcap"
    s3fs.S3FileSystem(skip_instance_cache=True).put_file(str(path), url.removeprefix("s3://"))
    copy = sparse_mcap(
        s3fs.S3FileSystem(skip_instance_cache=True), url.removeprefix("s3://"), tmp_path / "c.mcap"
    )
    assert copy is not None
    assert copy.fetched < 0.2 * copy.size  # the camera's chunks stayed on the store
    (remote,) = ftlog.load(url)
    (local,) = ftlog.load(path)
    for name in ("Fx", "Fy", "Fz", "Mx", "My", "Mz", "t"):
        assert (remote[name] == local[name]).all()
    assert remote.meta.source.file == url
    assert any("by ranged requests" in note for note in remote.meta.source.notes)


@pytest.mark.usefixtures("s3")
def test_a_ranged_copy_that_lacks_what_the_reader_asks_for_is_fetched_whole(tmp_path: Path) -> None:
    path = _camera_mcap(tmp_path / "push.mcap")
    url = f"{_bucket()}/push.mcap"
    s3fs.S3FileSystem(skip_instance_cache=True).put_file(str(path), url.removeprefix("s3://"))
    split = {"split_topic": "/camera"}  # the camera's frames as trial markers: its chunks are needed
    remote = ftlog.load(url, **split)
    local = ftlog.load(path, **split)
    assert [len(t) for t in remote] == [len(t) for t in local]
    assert len(remote) > 1
    assert not any("by ranged requests" in n for t in remote for n in t.meta.source.notes)


def _camera_bag(path: Path) -> Path:
    """A ROS 1 bag of a push (/ft) and then a camera's 20 frames of 400 kB, in chunks of their own."""
    store = bags.typestore(ros1=True)
    stamps, values = bags.signal(300)
    messages = [
        ("/ft", WRENCH, int(s), bags.wrench(store, int(s), v)) for s, v in zip(stamps, values, strict=True)
    ]
    rng = np.random.default_rng(1)
    for k in range(20):
        ns = int(stamps[0]) + k * 150_000_000
        header = bags._header(store, ns, "camera", k, ros1=True)
        pixels = rng.integers(0, 255, 400_000, dtype=np.uint8)
        frame = store.types[IMAGE](header=header, height=400, width=1000, encoding="mono8", is_bigendian=0,
                                   step=1000, data=pixels)  # fmt: skip
        messages.append(("/camera", IMAGE, ns, frame))
    return bags.write_ros1(path, messages, chunk_bytes=64_000)


@pytest.mark.usefixtures("s3")
def test_a_ros1_bag_on_s3_is_read_by_ranges_leaving_the_camera_out(tmp_path: Path) -> None:
    path = _camera_bag(tmp_path / "push.bag")
    url = f"{_bucket()}/push.bag"
    fs = s3fs.S3FileSystem(skip_instance_cache=True)
    fs.put_file(str(path), url.removeprefix("s3://"))
    copy = sparse_ros1(fs, url.removeprefix("s3://"), tmp_path / "copy.bag")
    assert copy is not None
    assert copy.skipped >= 18
    assert copy.fetched < 0.2 * copy.size
    (remote,) = ftlog.load(url)
    (local,) = ftlog.load(path)
    for name in ("Fx", "Fz", "Mz", "t"):
        assert (remote[name] == local[name]).all()
    assert any("by ranged requests" in note for note in remote.meta.source.notes)


@pytest.mark.usefixtures("s3")
def test_pool_workers_read_inputs_on_s3_with_clients_of_their_own(tmp_path: Path) -> None:
    lab = _lab(tmp_path / "lab", 6)
    inputs = _bucket()
    s3fs.S3FileSystem(skip_instance_cache=True).put(
        f"{lab}/", inputs.removeprefix("s3://") + "/", recursive=True
    )
    for command in (
        ("segment", inputs, "-j", "2"),
        ("convert", inputs, "-o", tmp_path / "ds", "-j", "2", "-q"),
    ):
        done = _ftlog(*command)
        assert done.returncode == 0, done.stderr
        assert "Traceback" not in done.stderr  # a client made before the fork, used after it, printed one
        assert "Task exception" not in done.stderr


def _one_line_error(done: subprocess.CompletedProcess[str]) -> str:
    assert done.returncode != 0
    assert "Traceback" not in done.stderr, done.stderr
    lines = [line for line in done.stderr.strip().splitlines() if not line.startswith("note:")]
    assert len(lines) == 1, done.stderr
    return lines[0]


def test_an_endpoint_that_is_down_or_an_option_that_is_off_is_one_line_within_30_s(tmp_path: Path) -> None:
    lab = _lab(tmp_path / "lab", 1)
    with socket.socket() as probe:  # a port nothing listens on
        probe.bind(("127.0.0.1", 0))
        down = f"http://127.0.0.1:{probe.getsockname()[1]}"
    env = {**os.environ, "AWS_ACCESS_KEY_ID": "k", "AWS_SECRET_ACCESS_KEY": "s", "AWS_ENDPOINT_URL": down}
    for command in (("convert", lab, "-o", "s3://ftlog/down"), ("info", "s3://ftlog/down")):
        started = time.monotonic()
        done = subprocess.run([str(BIN / "ftlog"), *map(str, command)], capture_output=True, text=True,
                              env=env, timeout=120, check=False)  # fmt: skip
        assert time.monotonic() - started < 30
        assert "the object store refused (EndpointConnectionError" in _one_line_error(done)
    for option, said in (("endpoint_url=notaurl", "http(s)://HOST:PORT"), ("config_kwargs=3", "JSON object"),
                         ("anon=perhaps", "true or false")):  # fmt: skip
        done = _ftlog("convert", lab, "-o", "s3://ftlog/x", "--storage-option", option)
        assert done.returncode == 2
        assert said in done.stderr
        assert "Traceback" not in done.stderr


def test_an_object_store_that_dies_mid_run_is_one_line_and_the_dataset_stays_whole(tmp_path: Path) -> None:
    lab = _lab(tmp_path / "lab", 40)
    with seaweed(tmp_path / "weed") as (env, server):
        url = "s3://ftlog/dying"
        child = subprocess.Popen([str(BIN / "ftlog"), "convert", lab, "-o", url, "-q", "-j", "1"],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                 env={**os.environ, **env})  # fmt: skip
        fs = s3fs.S3FileSystem(skip_instance_cache=True, key=env["AWS_ACCESS_KEY_ID"],
                               secret=env["AWS_SECRET_ACCESS_KEY"],
                               client_kwargs={"endpoint_url": env["AWS_ENDPOINT_URL"]})  # fmt: skip
        deadline = time.monotonic() + 120
        while not fs.exists("ftlog/dying/_index") and child.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)  # its first commit: the run is under way
            fs.invalidate_cache()
        os.killpg(server.pid, signal.SIGKILL)
        killed = time.monotonic()
        out, err = child.communicate(timeout=120)
        took = time.monotonic() - killed
    done = subprocess.CompletedProcess(child.args, child.returncode, out, err)
    if child.returncode == 0:
        pytest.skip("the convert finished before the server died")  # a fast machine: nothing to see
    assert "Traceback" not in err, err
    errors = [line for line in err.splitlines() if line.startswith("ftlog: error:")]
    assert errors, err
    assert all("object store" in line for line in errors), err
    assert len(done.stderr.strip().splitlines()) <= 2 + len(errors)
    assert took < 60


def test_keys_given_by_option_or_environment_are_stored_and_printed_nowhere(tmp_path: Path, s3) -> None:
    lab = _lab(tmp_path / "lab", 2)
    url = _bucket()
    secret = s3["AWS_SECRET_ACCESS_KEY"]
    env = {k: v for k, v in os.environ.items() if k not in ("AWS_ACCESS_KEY_ID", "AWS_SECRET_ACCESS_KEY")}
    options = ["--storage-option", f"key={s3['AWS_ACCESS_KEY_ID']}", "--storage-option", f"secret={secret}"]
    runs = [
        subprocess.run(
            [str(BIN / "ftlog"), *map(str, args), *options],
            capture_output=True,
            text=True,
            env=env,
            timeout=300,
            check=False,
        )
        for args in (("convert", lab, "-o", url, "-v"), ("info", url, "-v"), ("info", url, "--json"))
    ]
    runs.append(_ftlog("view", url, "--save", tmp_path / "v.rrd"))  # the keys from the environment
    assert [r.returncode for r in runs] == [0, 0, 0, 0], [r.stderr for r in runs]
    assert not [r for r in runs if secret in r.stdout + r.stderr]
    fs = s3fs.S3FileSystem(skip_instance_cache=True)
    root = url.removeprefix("s3://")
    assert not [k for k in fs.find(root) if secret.encode() in fs.cat_file(k)]
    assert secret.encode() not in (tmp_path / "v.rrd").read_bytes()


@pytest.mark.usefixtures("s3")
def test_a_killed_runs_stage_on_s3_is_removed_by_the_next_run_of_this_machine(tmp_path: Path) -> None:
    from ftlog.store.remote import run_host

    url = _bucket()
    assert _ftlog("convert", _lab(tmp_path / "lab", 1), "-o", url, "-q").returncode == 0
    fs = s3fs.S3FileSystem(skip_instance_cache=True)
    root = url.removeprefix("s3://")
    dead = f"{root}/_stage/{run_host()}-999999-deadbeef-0/push-000.parquet"  # pid 999999: long gone
    elsewhere = f"{root}/_stage/another-host-999999-deadbeef-0/push-000.parquet"  # maybe alive there
    for key in (dead, elsewhere):
        fs.pipe_file(key, b"staged")
    assert _ftlog("convert", _lab(tmp_path / "more", 1, first=5), "-o", url, "-q").returncode == 0
    fs.invalidate_cache()
    assert not fs.exists(dead)
    assert fs.exists(elsewhere)


@pytest.mark.usefixtures("s3")
@pytest.mark.parametrize("damage", ["../x.parquet", "/abs.parquet", "shared", "twice"])
def test_a_damaged_index_fragment_on_s3_is_one_line_as_locally(tmp_path: Path, damage: str) -> None:
    """A fragment naming a file outside the dataset, another trial's file, or an id twice: refused."""
    url = _bucket()
    assert _ftlog("convert", _lab(tmp_path / "lab", 2), "-o", url, "-q").returncode == 0
    rows = RemoteDataset(url).index().to_pylist()
    if damage == "shared":
        rows = [{**rows[1], "file": rows[0]["file"]}]  # the second trial said to be in the first's file
    elif damage == "twice":
        rows = [{**rows[0], "id": rows[1]["id"]}]  # a phantom: another id for the first trial's row
    else:
        rows = [{**rows[0], "file": damage}]
    RemoteDataset(url).update_index(rows)  # a later fragment: its rows win
    for command in (("info", url), ("segment", url), ("export", url, "-o", tmp_path / "out", "--to", "csv")):
        line = _one_line_error(_ftlog(*command))
        assert "not a trial file inside the dataset" in line or "share the file" in line or "holds" in line, (
            line
        )
