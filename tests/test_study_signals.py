"""A study on Ray stopped by SIGTERM or SIGHUP leaves no process behind and resumes."""

import importlib.util
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

import pytest

from planners.studies.definition import load_study
from planners.studies.runner import run_study

pytestmark = [pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                                 reason="the [ray] extra"),
              pytest.mark.xdist_group("ray")]  # one local Ray instance at a time

SCENARIO = """name = "tiny_base"
terrain = "sinusoid:A=0.3,a=0.5,B=0.3,b=0.5"
start = { x = -5.0, y = -4.0, heading_deg = 30.0 }
goal = { x = 5.0, y = 4.0 }
[planner]
max_steps = 12
candidates = 4
grid_points = 20
"""

STUDY = """name = "signals"
scenario = "tiny_base.toml"
planners = ["greedy"]
arms = ["none"]
time_limit = 300.0
[pairs]
count = 8
seed = 5
"""

DRIVER = """
import sys
from planners.studies.definition import load_study
from planners.studies.runner import run_study

result = run_study(load_study(sys.argv[1]), sys.argv[2], workers=2, figures=False)
sys.exit(130 if result.interrupted else 0)
"""


def _processes_naming(marker):
    """Pids of the processes whose command line mentions ``marker`` (Ray's temp folder)."""
    found = []
    for entry in pathlib.Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if marker in (entry / "cmdline").read_bytes().decode(errors="replace"):
                    found.append(int(entry.name))
            except OSError:
                continue
    return found


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP],  # SIGINT raises by itself
                         ids=lambda s: signal.Signals(s).name)
def test_a_stopped_ray_study_leaves_nothing_behind_and_resumes(tmp_path, signum):
    (tmp_path / "tiny_base.toml").write_text(SCENARIO)
    study_file = tmp_path / "study.toml"
    study_file.write_text(STUDY)
    out = tmp_path / "out"
    # every Ray process of this study names its folder (short: Ray's sockets live there)
    ray_dir = pathlib.Path(tempfile.mkdtemp(prefix="r", dir="/tmp"))
    env = dict(os.environ, RAY_TMPDIR=str(ray_dir), PYTHONPATH=os.pathsep.join(
        filter(None, (str(pathlib.Path(__file__).parents[1]), os.environ.get("PYTHONPATH")))))
    driver = subprocess.Popen([sys.executable, "-c", DRIVER, str(study_file), str(out)],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 300
        while not list((out / "jobs").glob("*.json")):
            assert driver.poll() is None, driver.stderr.read().decode()[-2000:]
            assert time.monotonic() < deadline, "no job finished"
            time.sleep(0.05)
        assert _processes_naming(str(ray_dir)), "Ray runs in processes of its own"
        driver.send_signal(signum)
        assert driver.wait(120) == 130, driver.stderr.read().decode()[-2000:]
    finally:
        driver.kill()
    deadline = time.monotonic() + 60
    while _processes_naming(str(ray_dir)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _processes_naming(str(ray_dir)) == []
    done = len(list((out / "jobs").glob("*.json")))
    assert 1 <= done < 8
    resumed = run_study(load_study(study_file), out, figures=False)
    assert resumed.resumed == done and len(resumed.rows) == 8 and resumed.failed == 0
