"""Parameter reference of the package's nodes, generated from the nodes themselves.

``python -m anglenav_ros.cli.node_docs > docs/nodes.md`` writes it; ``--check
docs/nodes.md`` exits 1 with a diff when the file no longer matches the code.  Each node
of the executables registry (:mod:`anglenav_ros.tools`, modules under
``anglenav_ros.nodes``) is constructed once, without spinning, and its declared
parameters are read back with their descriptors (type, range, read-only, description):
the table is what the running node declares, never a copy of it.  Values a packaged
params file (``config/*.yaml`` with a ``/<node>: ros__parameters:`` block) sets
differently are listed beside the code default.
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import inspect
import math
import os
import sys
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from anglenav_ros.common.config_files import read_yaml
from anglenav_ros.common.share_paths import share_path
from anglenav_ros.tools import TOOLS

__all__ = ["NodeParameter", "node_parameters", "nodes_markdown", "main"]

#: Parameters rclpy declares on every node; documented once, not per node.
RCLPY_PARAMETERS = ("use_sim_time", "start_type_description_service")
NODE_PACKAGE = "anglenav_ros.nodes."
COMMAND = "python -m anglenav_ros.cli.node_docs > docs/nodes.md"


@dataclass(frozen=True)
class NodeParameter:
    """One declared parameter as the node reports it."""

    name: str
    type: str
    default: Any
    description: str
    read_only: bool
    range: str


def _node_classes() -> Iterator[tuple[str, type]]:
    """(executable name, Node subclass) for every node executable in the registry."""
    from rclpy.node import Node

    for tool, (module_name, _, _) in TOOLS.items():
        if not module_name.startswith(NODE_PACKAGE):
            continue
        module = importlib.import_module(module_name)
        classes = [cls for _, cls in inspect.getmembers(module, inspect.isclass)
                   if issubclass(cls, Node) and cls.__module__ == module.__name__]
        # A base class with a subclass beside it is not the node the executable runs.
        classes = [c for c in classes if not any(o is not c and issubclass(o, c)
                                                 for o in classes)]
        if len(classes) != 1:
            raise RuntimeError(f"{module_name}: expected one rclpy Node subclass, found "
                               f"{[c.__name__ for c in classes]}")
        yield tool, classes[0]


def _range_text(descriptor: Any) -> str:
    for ranges in (descriptor.floating_point_range, descriptor.integer_range):
        if ranges:
            r = ranges[0]
            step = f", step {_value(r.step)}" if r.step not in (0, 1) else ""
            return f"{_value(r.from_value)} – {_value(r.to_value)}{step}"
    return ""


def node_parameters(node: Any) -> list[NodeParameter]:
    """The parameters ``node`` declared (declaration order), without rclpy's own."""
    from rclpy.exceptions import ParameterUninitializedException
    from rclpy.parameter import Parameter

    names = [n for n in node.list_parameters([], 0).names if n not in RCLPY_PARAMETERS]
    descriptors = node.describe_parameters(names)
    out = []
    for name, descriptor in zip(names, descriptors):
        try:
            parameter = node.get_parameter(name)
            value, kind = parameter.value, parameter.type_
        except ParameterUninitializedException:  # declared with a type and no value
            value, kind = None, descriptor.type
        out.append(NodeParameter(
            name=name, type=Parameter.Type(kind).name.lower(),
            default=value, description=" ".join(descriptor.description.split()),
            read_only=bool(descriptor.read_only), range=_range_text(descriptor)))
    return out


def _flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def packaged_params(node_name: str, config_dir: Path) -> tuple[str, dict[str, Any]] | None:
    """``(file name, flat values)`` of the packaged params file for ``node_name``, if any."""
    for path in sorted(config_dir.glob("*.yaml")):
        data = read_yaml(path, "params file")
        if not isinstance(data, Mapping):
            continue
        for key in (f"/{node_name}", node_name):
            block = data.get(key)
            if isinstance(block, Mapping) and isinstance(block.get("ros__parameters"),
                                                        Mapping):
                return path.name, _flatten(block["ros__parameters"])
    return None


def _value(value: Any) -> str:
    """A parameter value as it would be written in a params file."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        text = f"{value:.6g}"
        return text if not math.isfinite(value) or any(c in text for c in ".e") \
            else text + ".0"
    if isinstance(value, str):
        return value if value else '""'
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    return str(value)


def _same(a: Any, b: Any) -> bool:
    if hasattr(a, "tolist"):
        a = a.tolist()
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        try:
            return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=0.0)
        except (TypeError, ValueError):
            return False
    return bool(a == b)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def node_table(tool: str, summary: str, node_name: str, params: list[NodeParameter],
               packaged: tuple[str, dict[str, Any]] | None) -> list[str]:
    """Markdown section of one node."""
    lines = [f"## `{tool}`", "", f"{summary[0].upper()}{summary[1:]}.",
             f"Node name `{node_name}`; `ros2 run anglenav_ros {tool} --help` describes its "
             "topics.", ""]
    header = ["parameter", "type", "default"]
    if packaged is not None:
        header.append(f"`config/{packaged[0]}`")
        lines += [f"The `config/{packaged[0]}` column shows the packaged value where it "
                  "differs from the code default.", ""]
    header += ["range", "description"]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for p in params:
        default = "unset" if p.default is None else f"`{_cell(_value(p.default))}`"
        row = [f"`{p.name}`", p.type, default]
        if packaged is not None:
            value = packaged[1].get(p.name)
            row.append("" if value is None or _same(p.default, value)
                       else f"`{_cell(_value(value))}`")
        description = p.description + (" (read-only)" if p.read_only else "")
        row += [p.range, _cell(description)]
        lines.append("| " + " | ".join(row) + " |")
    return lines + [""]


def nodes_markdown(config_dir: Path | None = None) -> str:
    """The whole of ``docs/nodes.md``."""
    import rclpy

    config_dir = share_path("config") if config_dir is None else config_dir
    lines = [
        "# Node parameters",
        "",
        "Generated from the nodes' own declarations (each node is constructed and its",
        "declared parameters read back); do not edit by hand. Whenever a node's",
        "parameters change (after a merge too), regenerate it:",
        "",
        f"    {COMMAND}",
        "",
        "`test/cli/test_node_docs.py` fails while this file differs from the code. Every",
        "node also takes rclpy's `use_sim_time`. Set parameters with `--ros-args -p",
        "name:=value` or `--params-file FILE`; a value outside its range, or one the",
        "node's own checks refuse, is rejected with the reason.",
        "",
    ]
    for tool, cls in _node_classes():
        rclpy.init(args=[])
        try:
            node = cls()
            try:
                params = node_parameters(node)
                name = node.get_name()
            finally:
                node.destroy_node()
        finally:
            rclpy.try_shutdown()
        lines += node_table(tool, TOOLS[tool][2].removeprefix("node: "), name, params,
                            packaged_params(name, config_dir))
    return "\n".join(lines).rstrip("\n") + "\n"


def main(argv: list[str] | None = None) -> int:
    """Print the reference, or compare it with a file (``--check``)."""
    parser = argparse.ArgumentParser(
        prog="python -m anglenav_ros.cli.node_docs",
        description="Markdown parameter tables of the package's nodes, read from the nodes "
                    "themselves (each constructed once, not spun; DDS discovery off unless "
                    "ROS_AUTOMATIC_DISCOVERY_RANGE is set).")
    parser.add_argument("--check", metavar="FILE",
                        help="compare with FILE instead of printing; exit 1 and show a diff "
                             "if it differs")
    args = parser.parse_args(argv)
    # Nothing to discover: documenting a node needs no peers.
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    text = nodes_markdown()
    if args.check is None:
        sys.stdout.write(text)
        return 0
    path = Path(args.check)
    try:
        current = path.read_text(encoding="utf-8")
    except OSError as exc:
        print(f"node_docs: cannot read {path}: {exc}", file=sys.stderr)
        return 2
    if current == text:
        return 0
    sys.stdout.writelines(difflib.unified_diff(
        current.splitlines(keepends=True), text.splitlines(keepends=True),
        str(path), "generated from the nodes"))
    print(f"node_docs: {path} is out of date; regenerate with: {COMMAND}", file=sys.stderr)
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
