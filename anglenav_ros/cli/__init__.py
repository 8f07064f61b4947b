"""Command-line tools of anglenav_ros (each ``main(argv=None) -> int``)."""
