"""Build and install anglenav_ros (ament_python): code, executables and share data."""

from __future__ import annotations

import runpy
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "anglenav_ros"
HERE = Path(__file__).resolve().parent
TOOLS = runpy.run_path(str(HERE / PACKAGE / "tools.py"))["TOOLS"]


def share_files(folder: str, patterns: tuple[str, ...]) -> list[tuple[str, list[str]]]:
    """List ``(share/anglenav_ros/<dir>, [files])`` for every file under ``folder``."""
    groups: dict[str, list[str]] = {}
    root = HERE / folder
    if not root.is_dir():
        return []
    for pattern in patterns:
        for path in sorted(root.rglob(pattern)):
            if path.is_file() and "__pycache__" not in path.parts:
                relative = path.relative_to(HERE)
                target = str(Path("share") / PACKAGE / relative.parent)
                groups.setdefault(target, []).append(str(relative))
    return sorted(groups.items())


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml", "README.md", "LICENSE"]),
        *share_files("config", ("*.yaml", "*.xml")),
        *share_files("launch", ("*.launch.py",)),
        *share_files("bags", ("*.yaml", "*.mcap", "*.md")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="anglenav_ros maintainers",
    maintainer_email="maintainers@anglenav-ros.dev",
    description="Angle-based homing with a panoramic camera (Bekris, Argyros, Kavraki) "
                "for ROS 2 Jazzy.",
    license="Apache-2.0",
    license_files=["LICENSE"],
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            f"{name} = {module}:{function}" for name, (module, function, _) in TOOLS.items()
        ],
    },
)
