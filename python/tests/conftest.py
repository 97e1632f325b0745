"""Fixtures of the dfav package's tests: the repository's release binaries (built by
scripts/build.sh, as scripts/test.sh does before it runs these), unique run ids, and `dfav run`
started in the background with a free seat."""

import os
import subprocess
import sys
import uuid
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BIN = REPO / "target" / "release"
# The package of this checkout (not an installed copy), and the examples' laws.
sys.path.insert(0, str(REPO / "python"))
sys.path.insert(0, str(REPO / "examples" / "python"))


def binary(name):
    """A release binary of the repository; a test that needs a missing one fails and says why."""
    path = BIN / name
    if not path.exists():
        pytest.fail(f"{path} is missing: build it with scripts/build.sh mission (and gateway)")
    return path


@pytest.fixture
def run_id(request):
    return f"py-{request.node.name[:24]}-{uuid.uuid4().hex[:8]}".replace("_", "-")


class Run:
    """`dfav run SCENARIO ARGS --run-id ID --out DIR` in the background."""

    def __init__(self, run_id, out, args, scenario="hover-step.toml"):
        self.run_id = run_id
        self.out = out
        env = dict(os.environ, IOX2_LOG_LEVEL="Error")
        self.proc = subprocess.Popen(
            [str(binary("dfav")), "run", str(REPO / "scenarios" / scenario), "--no-bridge",
             "--run-id", run_id, "--out", str(out), *args],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, text=True,
        )

    def finish(self, timeout=120):
        """Wait for the run; (exit code, stderr, report.json as a dict or None)."""
        import json

        _, err = self.proc.communicate(timeout=timeout)
        path = self.out / "report.json"
        report = json.loads(path.read_text()) if path.exists() else None
        return self.proc.returncode, err, report

    def stop(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture
def start_run(tmp_path):
    runs = []

    def start(run_id, *args, scenario="hover-step.toml"):
        r = Run(run_id, tmp_path / run_id, list(args), scenario)
        runs.append(r)
        return r

    yield start
    for r in runs:
        r.stop()
