"""ament_flake8 on the package, as every ROS 2 Python package runs it (config: .ci/)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PATHS = ("anglenav_ros", "launch", "test", "setup.py")

# In a process of its own: flake8 forks worker processes, and a fork of this test process
# (whose earlier tests started DDS participants and their threads) can crash.
RUN = """
import sys
from ament_flake8.main import main_with_errors
rc, errors = main_with_errors(argv=sys.argv[1:])
print(f"{len(errors)} code style errors")
sys.exit(rc)
"""


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8() -> None:
    pytest.importorskip("ament_flake8.main", reason="pip install -r .ci/requirements.txt")
    proc = subprocess.run(
        [sys.executable, "-c", RUN, "--config", str(REPO / ".ci" / "ament_flake8.ini"), *PATHS],
        cwd=REPO, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-20000:] + proc.stderr[-5000:]
