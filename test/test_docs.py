"""The README stays a first screen, and what it and docs/ point at exists."""

from __future__ import annotations

import importlib
import re
import unicodedata
from pathlib import Path

import pytest

from anglenav_ros.tools import TOOLS

REPO = Path(__file__).resolve().parent.parent
README = REPO / "README.md"
README_MAX_LINES = 320
DOC_FILES = [README, *sorted((REPO / "docs").rglob("*.md"))]

_FENCE = re.compile(r"^(```|~~~).*?^\1", re.M | re.S)
_INDENTED = re.compile(r"^(?: {4}|\t).*$", re.M)
_INLINE_CODE = re.compile(r"`[^`\n]*`")
_LINK = re.compile(r"!?\[[^\]\n]*\]\(\s*([^)\s]+)(?:\s+\"[^\"]*\")?\s*\)")
_HEADING = re.compile(r"^#{1,6}\s+(.*?)\s*#*\s*$", re.M)


def _prose(text: str) -> str:
    """Markdown without code blocks and inline code (links there are not links)."""
    return _INLINE_CODE.sub("", _INDENTED.sub("", _FENCE.sub("", text)))


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to '-'."""
    text = heading.replace("`", "").strip().lower()
    kept = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in "LN")
    return kept.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = _FENCE.sub("", path.read_text(encoding="utf-8"))
    return {_slug(h) for h in _HEADING.findall(text)}


def _links(path: Path) -> list[str]:
    return _LINK.findall(_prose(path.read_text(encoding="utf-8")))


def test_readme_is_a_first_screen() -> None:
    lines = README.read_text(encoding="utf-8").count("\n")
    assert lines <= README_MAX_LINES, (
        f"README.md has {lines} lines (at most {README_MAX_LINES}); move detail to docs/")


def test_slug_follows_github() -> None:
    assert _slug("Cylindrical (unwrapped) panorama, W × H pixels") == \
        "cylindrical-unwrapped-panorama-w--h-pixels"
    assert _slug("## `tracker`".lstrip("# ")) == "tracker"
    assert _slug("The lab scene (the paper's Sec. V)") == "the-lab-scene-the-papers-sec-v"


@pytest.mark.parametrize("doc", DOC_FILES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_and_image_exists(doc: Path) -> None:
    broken = []
    for target in _links(doc):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition("#")
        path = (doc.parent / file_part).resolve() if file_part else doc
        if not path.exists():
            broken.append(f"{target} (no such file)")
        elif anchor and path.suffix == ".md" and anchor not in _anchors(path):
            broken.append(f"{target} (no heading #{anchor} in {path.name})")
    assert not broken, f"{doc.relative_to(REPO)}: broken links: {broken}"


def _section(title: str) -> str:
    text = README.read_text(encoding="utf-8")
    start = text.index(f"\n## {title}")
    end = text.find("\n## ", start + 1)
    return text[start:end if end >= 0 else None]


def test_executables_table_lists_the_registry() -> None:
    rows = [line for line in _section("Executables").splitlines()
            if line.startswith("| `")]
    listed = {name for row in rows for name in re.findall(r"`([^`]+)`", row.split("|")[1])}
    assert listed == set(TOOLS), (
        f"README executables differ from anglenav_ros/tools.py: missing "
        f"{sorted(set(TOOLS) - listed)}, unknown {sorted(listed - set(TOOLS))}")


def _defined_tests() -> set[str]:
    names: set[str] = set()
    for path in (REPO / "test").rglob("test_*.py"):
        names.update(re.findall(r"^def (test_\w+)", path.read_text(encoding="utf-8"), re.M))
    return names


def _resolves(token: str, tests: set[str]) -> bool:
    if token.startswith("test_") and "/" not in token and "." not in token:
        return token in tests
    if "/" in token or re.search(r"\.(py|yaml|png|json|md)$", token):
        roots = (REPO, REPO / "anglenav_ros", REPO / "docs" / "results")
        return any((root / token).exists() for root in roots)
    head, *rest = token.split(".")
    for layer in ("nav", "vision", "sim"):
        obj: object = importlib.import_module(f"anglenav_ros.{layer}")
        if hasattr(obj, head):
            obj = getattr(obj, head)
            for part in rest:
                if not hasattr(obj, part):
                    return False
                obj = getattr(obj, part)
            return True
    return False


def test_paper_table_names_code_tests_and_results_that_exist() -> None:
    tests = _defined_tests()
    unknown = []
    for row in _section("Where the paper is in the code").splitlines():
        if not row.startswith("| ") or row.startswith("| paper"):
            continue
        for token in re.findall(r"`([^`]+)`", "|".join(row.split("|")[2:])):
            if " " not in token and not _resolves(token, tests):
                unknown.append(token)
    assert not unknown, f"README 'Where the paper is in the code' names what is not there: " \
                        f"{unknown}"
