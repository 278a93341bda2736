"""The wheel: ftlog.converters and ftlog.blueprints inside ftlog, nothing at top level, and it runs."""

import json
import os
import subprocess
import sys
import sysconfig
import zipfile

import pytest

from .conftest import ROOT, SAMPLES

pytestmark = pytest.mark.slow  # builds a wheel: run by make test and .ci/run, not make test-fast


def test_wheel_installs_subpackages_under_ftlog(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-q", "-w", str(tmp_path)],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("ftlog-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names}
    assert tops == {"ftlog", f"{wheel.name.split('-')[0]}-{wheel.name.split('-')[1]}.dist-info"}
    assert "ftlog/converters/csv/reader.py" in names
    assert "ftlog/converters/registry.py" in names
    assert "ftlog/blueprints/__init__.py" in names
    assert "ftlog/py.typed" in names

    unpacked = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(unpacked)
    # -S: no .pth files, so the editable install of the checkout is out of the way.
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(unpacked), sysconfig.get_paths()["purelib"]])}
    script = (
        "import ftlog, ftlog.converters.csv.reader, sys, json; "
        "from ftlog.cli import main; "
        "assert ftlog.__file__.startswith(sys.argv[1]), ftlog.__file__; "
        "sys.exit(main(['info', sys.argv[2], '--json']))"
    )
    result = subprocess.run(
        [
            sys.executable,
            "-S",
            "-c",
            script,
            str(unpacked),
            str(SAMPLES / "rostopic" / "push_rostopic_wrench.csv"),
        ],
        capture_output=True,
        text=True,
        env=env,
        check=False,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["samples"] == 600


def _wheel_from(tree, out):
    """Build a wheel from a source tree; return the names it holds."""
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(tree), "--no-deps", "-q", "-w", str(out)],
                   check=True, capture_output=True)  # fmt: skip
    (wheel,) = out.glob("ftlog-*.whl")
    return zipfile.ZipFile(wheel).namelist()


def _has_both_packages_once(names):
    for package in ("converters", "blueprints"):
        inits = [n for n in names if n.endswith(f"/{package}/__init__.py")]
        assert inits == [f"ftlog/{package}/__init__.py"], inits
    assert "ftlog/converters/csv/reader.py" in names
    assert {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")} == {"ftlog"}


def test_a_wheel_builds_from_a_git_archive_zip_and_a_clone_without_symlinks(tmp_path):
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    archive = tmp_path / "src.zip"
    subprocess.run(
        ["git", "-C", str(ROOT), "archive", "--format=zip", "-o", str(archive), "HEAD"], check=True
    )
    unzipped = tmp_path / "zip"
    zipfile.ZipFile(archive).extractall(unzipped)  # links come out as small text files, as on Windows
    _has_both_packages_once(_wheel_from(unzipped, tmp_path / "from-zip"))
    clone = tmp_path / "clone"
    subprocess.run(["git", "-c", "core.symlinks=false", "clone", "-q", str(ROOT), str(clone)], check=True)
    assert not (clone / "converters").is_symlink()  # a text file naming ftlog/converters
    _has_both_packages_once(_wheel_from(clone, tmp_path / "from-clone"))
