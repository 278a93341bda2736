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
    assert "ftlog/converters/csv.py" in names
    assert "ftlog/converters/registry.py" in names
    assert "ftlog/blueprints/__init__.py" in names
    assert "ftlog/py.typed" in names

    unpacked = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(unpacked)
    # -S: no .pth files, so the editable install of the checkout is out of the way.
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(unpacked), sysconfig.get_paths()["purelib"]])}
    script = (
        "import ftlog, ftlog.converters.csv, sys, json; "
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
