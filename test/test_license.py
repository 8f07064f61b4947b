"""The LICENSE file is the license package.xml and setup.py declare."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def test_license_file_matches_the_declared_license() -> None:
    from catkin_pkg.package import parse_package

    text = (REPO / "LICENSE").read_text()
    assert "Apache License" in text and "Version 2.0, January 2004" in text
    assert "TERMS AND CONDITIONS FOR USE, REPRODUCTION, AND DISTRIBUTION" in text
    assert [str(x) for x in parse_package(str(REPO / "package.xml")).licenses] == \
        ["Apache-2.0"]
    assert 'license="Apache-2.0"' in (REPO / "setup.py").read_text()
