"""ament_pep257 on the package's code, with the docstring rules its ruff config applies.

pep257 convention; D401 (imperative mood), D105 and D107 (magic methods, __init__) off
as in .ci/ruff.toml, D402 off because
pydocstyle flags any ``name(`` in a summary (ruff's D402 still runs).  The tests are left
to ruff, which waives docstrings there per file; sim/kinematics.py's Protocol stubs carry
``# noqa: D102`` that pydocstyle does not see under a decorator.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
ARGS = ("anglenav_ros", "launch", "--convention", "pep257",
        "--add-ignore", "D401", "D105", "D107", "D402",
        "--exclude", "anglenav_ros/sim/kinematics.py")
# In a process of its own, like test_flake8: no fork of a process with DDS threads.
RUN = "import sys; from ament_pep257.main import main; sys.exit(main(argv=sys.argv[1:]))"


@pytest.mark.pep257
@pytest.mark.linter
def test_pep257() -> None:
    pytest.importorskip("ament_pep257.main", reason="pip install -r .ci/requirements.txt")
    proc = subprocess.run([sys.executable, "-c", RUN, *ARGS], cwd=REPO,
                          capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, "docstring style errors:\n" + proc.stdout[-20000:] \
        + proc.stderr[-5000:]
