"""``bench latency``'s pairing of messages with the commands computed from them."""

from __future__ import annotations

from anglenav_ros.benchmarks.latency import _match, _pair


def test_each_message_gets_the_first_command_stamped_before_the_next() -> None:
    published = [100, 200, 300, 400]
    # (stamp, arrival): a command for 100, two for 200 (the second is a repeat), none
    # for 300 (deferred past 400 by the rate ceiling), one for 400.
    commands = [(450, 460), (105, 108), (210, 215), (250, 251)]
    assert _pair(published, commands) == [108, 215, None, 460]
    latencies, unmatched = _match(published, commands)
    assert latencies == [8e-6, 1.5e-5, 6e-5] and unmatched == 1


def test_commands_stamped_before_any_message_are_ignored() -> None:
    assert _pair([100], [(50, 60)]) == [None]
    assert _pair([], [(50, 60)]) == []
