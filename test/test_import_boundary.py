"""The layers' import boundary: the ROS-free core never reaches rclpy or message packages.

``common`` < ``nav`` < ``vision`` < ``sim``: each core layer imports only the standard
library, numpy, OpenCV, PyYAML and the layers below it (``nav`` nothing above itself).
Only ``bagio``, ``nodes``, ``cli`` and ``benchmarks`` may import rclpy or messages.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "anglenav_ros"
CORE_LAYERS = ("common", "nav", "vision", "sim")
UPPER_LAYERS = ("bagio", "nodes", "cli", "benchmarks")
THIRD_PARTY = {"numpy", "cv2", "yaml"}
# share_paths asks the ament index for the installed share directory when there is one.
OPTIONAL = {"common": {"ament_index_python"}}
ROOT_MODULES = {"__init__.py", "__main__.py", "tools.py"}


def imported_modules(path: Path, root: Path) -> list[tuple[int, str]]:
    """Every absolute module name ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = ".".join(path.relative_to(root.parent).with_suffix("").parts[:-1])
    names: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.extend((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                module = f"{base}.{node.module}" if node.module else base
            else:
                module = node.module or ""
            names.append((node.lineno, module))
    return names


def breaches(layer: str, root: Path = PACKAGE) -> list[str]:
    """Imports of the core ``layer`` that cross its boundary, as ``file:line: module``."""
    allowed_layers = CORE_LAYERS[: CORE_LAYERS.index(layer) + 1]
    allowed_external = THIRD_PARTY | OPTIONAL.get(layer, set())
    found = []
    for path in sorted((root / layer).rglob("*.py")):
        for line, module in imported_modules(path, root):
            top = module.split(".")[0]
            if top == "anglenav_ros":
                parts = module.split(".")
                ok = len(parts) > 1 and parts[1] in allowed_layers
            else:
                ok = top in sys.stdlib_module_names or top in allowed_external
            if not ok:
                found.append(f"{path.relative_to(root.parent)}:{line}: {module}")
    return found


@pytest.mark.parametrize("layer", CORE_LAYERS)
def test_core_layer_imports_only_what_lies_below_it(layer: str) -> None:
    assert breaches(layer) == []


def test_the_checker_sees_a_breach(tmp_path: Path) -> None:
    """A module importing rclpy or a higher layer is reported with its line."""
    nav = tmp_path / "anglenav_ros" / "nav"
    nav.mkdir(parents=True)
    (nav / "_boundary_probe.py").write_text(
        "import rclpy\nfrom anglenav_ros.vision import camera\nfrom . import angles\n"
        "import numpy\nfrom anglenav_ros.common.errors import ConfigError\n")
    found = breaches("nav", tmp_path / "anglenav_ros")
    assert found == ["anglenav_ros/nav/_boundary_probe.py:1: rclpy",
                     "anglenav_ros/nav/_boundary_probe.py:2: anglenav_ros.vision"]


def test_no_module_sits_flat_in_the_package_root() -> None:
    flat = {p.name for p in PACKAGE.glob("*.py")}
    assert flat == ROOT_MODULES


def test_every_layer_is_a_documented_package_with_all() -> None:
    for layer in CORE_LAYERS + UPPER_LAYERS:
        init = PACKAGE / layer / "__init__.py"
        tree = ast.parse(init.read_text())
        assert ast.get_docstring(tree), f"{layer} has no docstring"
        if layer in CORE_LAYERS + ("bagio",):
            assert any(isinstance(n, ast.Assign) and
                       any(getattr(t, "id", None) == "__all__" for t in n.targets)
                       for n in tree.body), f"{layer}/__init__.py has no __all__"
