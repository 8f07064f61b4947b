"""``reindex``: rebuild a bag's metadata.yaml and MCAP summaries, like ``ros2 bag reindex``.

    python -m anglenav_ros reindex BAG_DIR

For a recording that was killed (SIGKILL, OOM, power cut): every MCAP chunk that reached
the disk whole is kept, in order and with its times; the cut-off tail is dropped.
Complete files are left as they are.  Prints a JSON summary (messages per file, whether
it was rewritten, bytes dropped).
"""

from __future__ import annotations

import argparse
import json
import sys

from anglenav_ros.common.errors import AnglenavError

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """Run ``reindex``; 0 on success, 1 when the directory holds no usable MCAP file."""
    parser = argparse.ArgumentParser(
        prog="reindex", description=__doc__.split("\n\n")[0].replace("``", ""))
    parser.add_argument("bag_directory", help="rosbag2 directory with .mcap files")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    from anglenav_ros.bagio.reindex import reindex

    try:
        report = reindex(args.bag_directory)
    except (AnglenavError, OSError) as exc:
        print(f"reindex: error: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(report.as_dict()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
