"""MCAP episode logs for Foxglove: the writer (`EpisodeLogger`), the scene geometry and the reader behind `hrl inspect`."""

from hrl.mcaplog.geometry import build_scene, quat_wxyz_to_xyzw
from hrl.mcaplog.reader import McapReport, NotMcapError, format_report, read_report
from hrl.mcaplog.writer import EpisodeLogger, episode_outcome, episode_path, file_digest, part_path

__all__ = [
    "EpisodeLogger", "McapReport", "NotMcapError", "build_scene", "episode_outcome", "episode_path",
    "file_digest", "format_report", "part_path", "quat_wxyz_to_xyzw", "read_report",
]
