"""reindex: metadata and summaries rebuilt from MCAP files cut short, as ros2 bag reindex."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import pytest
import yaml

from anglenav_ros.bagio import bag
from anglenav_ros.bagio.reindex import reindex
from anglenav_ros.common.errors import BagError


def _counting_bag(path: Path, count: int = 400, chunk_bytes: int = 2048) -> Path:
    from std_msgs.msg import String

    with bag.BagWriter(path, chunk_bytes=chunk_bytes) as writer:
        for i in range(count):
            writer.write("/count", String(data=f"{i:05d}"), 10**9 + i * 1000)
    return path


def _chunk_ends(file: Path) -> list[int]:
    """File offsets where each chunk (with its message indexes) ends."""
    from mcap.reader import make_reader

    with file.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    return [c.chunk_start_offset + c.chunk_length + c.message_index_length
            for c in summary.chunk_indexes]


def _numbers(path: Path) -> list[int]:
    return [int(m.data) for _, m, _ in bag.read_bag(path)]


@pytest.mark.parametrize("inside", [0.0, 0.5])
def test_cut_off_bag_keeps_every_whole_chunk_in_order(tmp_path: Path, inside: float) -> None:
    path = _counting_bag(tmp_path / "b")
    file = path / "b.mcap"
    ends = _chunk_ends(file)
    assert len(ends) > 5
    # cut in the middle of chunk 5 (or right at its start): chunks 0-4 are whole
    cut = ends[4] + int(inside * (ends[5] - ends[4]))
    kept = _chunk_end_time(file, 4)  # the last time of chunk 4: messages are in time order
    file.write_bytes(file.read_bytes()[:cut])
    (path / "metadata.yaml").unlink()
    with pytest.raises(BagError, match="reindex"):
        bag.bag_info(path)

    report = reindex(path)
    assert report.files[0].complete is False
    assert report.files[0].dropped_bytes == cut - ends[4]
    numbers = _numbers(path)
    # exactly the messages of the five whole chunks survive, in order
    assert numbers == list(range(len(numbers)))
    assert 10**9 + (len(numbers) - 1) * 1000 == kept
    times = [t for _, _, t in bag.read_bag(path)]
    assert times == [10**9 + i * 1000 for i in range(len(numbers))]
    info = bag.check_bag(path)  # summary, CRCs and metadata agree
    assert info.message_count == len(numbers) and info.topics["/count"].msgtype == \
        "std_msgs/msg/String"
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["files"][0]["message_count"] == len(numbers)
    assert meta["topics_with_message_count"][0]["topic_metadata"][
        "type_description_hash"].startswith("RIHS01_")


def _chunk_end_time(file: Path, index: int) -> int:
    from mcap.reader import make_reader

    with file.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    return summary.chunk_indexes[index].message_end_time


def test_complete_bag_is_left_alone_and_metadata_rebuilt(tmp_path: Path) -> None:
    path = _counting_bag(tmp_path / "b", count=50)
    digest = hashlib.sha256((path / "b.mcap").read_bytes()).hexdigest()
    before = yaml.safe_load((path / "metadata.yaml").read_text())
    (path / "metadata.yaml").unlink()
    report = reindex(path)
    assert report.files[0].complete and report.message_count == 50
    assert hashlib.sha256((path / "b.mcap").read_bytes()).hexdigest() == digest
    after = yaml.safe_load((path / "metadata.yaml").read_text())
    for key in ("message_count", "duration", "starting_time", "relative_file_paths"):
        assert after["rosbag2_bagfile_information"][key] == \
            before["rosbag2_bagfile_information"][key]
    assert _numbers(path) == list(range(50))


def test_split_bag_is_reindexed_file_by_file(tmp_path: Path) -> None:
    a = _counting_bag(tmp_path / "a", count=30)
    split = tmp_path / "split"
    split.mkdir()
    shutil.copy(a / "a.mcap", split / "split_0.mcap")
    from std_msgs.msg import String

    with bag.BagWriter(tmp_path / "b") as writer:
        for i in range(30, 45):
            writer.write("/count", String(data=f"{i:05d}"), 10**9 + i * 1000)
    data = (tmp_path / "b" / "b.mcap").read_bytes()
    (split / "split_1.mcap").write_bytes(data[:-30])  # footer gone
    report = reindex(split)
    assert [f.complete for f in report.files] == [True, False]
    meta = yaml.safe_load((split / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == ["split_0.mcap", "split_1.mcap"]
    assert _numbers(split) == list(range(45))


def test_reindex_refuses_what_is_not_an_mcap_bag(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="no .mcap file"):
        reindex(tmp_path)
    (tmp_path / "x.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError, match="not an MCAP file"):
        reindex(tmp_path)
    with pytest.raises(BagError, match="no such bag"):
        reindex(tmp_path / "missing")
