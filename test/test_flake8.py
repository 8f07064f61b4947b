"""ament_flake8 on the package, as every ROS 2 Python package runs it (config: .ci/)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PATHS = ("anglenav_ros", "launch", "test", "setup.py")


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8() -> None:
    main = pytest.importorskip("ament_flake8.main", reason="pip install -r .ci/requirements.txt")
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        rc, errors = main.main_with_errors(
            argv=["--config", str(REPO / ".ci" / "ament_flake8.ini"), *PATHS])
    finally:
        os.chdir(cwd)
    assert rc == 0, f"{len(errors)} code style errors:\n" + "\n".join(errors)
