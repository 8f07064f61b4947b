"""Registry of the package's executables: name -> (module, function, summary).

Shared by ``python -m anglenav_ros <name>`` and by ``setup.py`` (console scripts
installed to ``lib/anglenav_ros/<name>``).  Standard library only: ``setup.py``
reads this file before anything is installed.
"""

from __future__ import annotations

TOOLS: dict[str, tuple[str, str, str]] = {
    "tracker": ("anglenav_ros.nodes.tracker_node", "main",
                "node: colour-blob tracker, panoramic images -> landmark bearings"),
    "homing": ("anglenav_ros.nodes.homing_node", "main",
               "node: hybrid-automaton homing, bearings -> cmd_vel, snapshot services"),
    "sim": ("anglenav_ros.nodes.sim_node", "main",
            "node: simulated B21R-style base and panoramic camera in the lab scene"),
    "demo": ("anglenav_ros.cli.demo", "main",
             "closed-loop simulated homing run over DDS (sim + tracker + homing)"),
    "reachability": ("anglenav_ros.cli.reachability", "main",
                     "reachability map of a control law over a grid of goals"),
    "track": ("anglenav_ros.cli.track", "main",
              "run the tracker over image files or a bag, write bearings JSON"),
    "calibrate": ("anglenav_ros.cli.calibrate", "main",
                  "learn landmark colours from labelled image regions, write tracker YAML"),
    "experiment": ("anglenav_ros.cli.experiment", "main",
                   "the paper's Table I/II protocol in simulation"),
    "record": ("anglenav_ros.cli.record", "main",
               "record topics to a rosbag2 MCAP bag (where rosbag2 is not installed)"),
    "reindex": ("anglenav_ros.cli.reindex", "main",
                "rebuild metadata.yaml and MCAP summaries of a bag cut short (ros2 bag reindex)"),
    "play": ("anglenav_ros.cli.play", "main",
             "play a rosbag2 MCAP bag over DDS with /clock (where rosbag2 is not installed)"),
    "bench": ("anglenav_ros.cli.bench", "main",
              "benchmarks: tracker and reachability speed against in-run baselines"),
}
