"""ament_pep257 on the package's code, with the docstring rules its ruff config applies.

pep257 convention; D401 (imperative mood), D105 and D107 (magic methods, __init__) off
as in .ci/ruff.toml, D402 off because
pydocstyle flags any ``name(`` in a summary (ruff's D402 still runs).  The tests are left
to ruff, which waives docstrings there per file; sim/kinematics.py's Protocol stubs carry
``# noqa: D102`` that pydocstyle does not see under a decorator.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.pep257
@pytest.mark.linter
def test_pep257() -> None:
    main = pytest.importorskip("ament_pep257.main", reason="pip install -r .ci/requirements.txt")
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        rc = main.main(argv=["anglenav_ros", "launch", "--convention", "pep257",
                             "--add-ignore", "D401", "D105", "D107", "D402",
                             "--exclude", "anglenav_ros/sim/kinematics.py"])
    finally:
        os.chdir(cwd)
    assert rc == 0, "docstring style errors (printed above)"
