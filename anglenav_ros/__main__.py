"""``python -m anglenav_ros <tool> [args...]``: run any of the package's executables."""

from __future__ import annotations

import importlib
import sys

from anglenav_ros.tools import TOOLS


def _usage() -> str:
    width = max(len(name) for name in TOOLS)
    lines = ["usage: python -m anglenav_ros <tool> [args...]", "", "tools:"]
    lines += [f"  {name:<{width}}  {summary}" for name, (_, _, summary) in TOOLS.items()]
    lines += ["", "Each tool takes --help.  On a ROS 2 install: ros2 run anglenav_ros <tool>."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Dispatch to the tool named by the first argument."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(_usage())
        return 0
    name, rest = args[0], args[1:]
    if name not in TOOLS:
        print(f"anglenav_ros: unknown tool {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    module_name, function_name, _ = TOOLS[name]
    function = getattr(importlib.import_module(module_name), function_name)
    # Each tool reads sys.argv as its console script would: argparse takes
    # sys.argv[1:], rclpy.init() takes the whole list (for --ros-args).
    sys.argv = [f"anglenav_ros {name}", *rest]
    result = function()
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
