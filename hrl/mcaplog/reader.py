"""Reads an episode MCAP front to back, as far as it goes: topics, metadata, option timeline, truncation."""

from __future__ import annotations

import json
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from mcap.exceptions import EndOfFile
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from hrl.mcaplog.writer import METADATA_NAME, START_METADATA_NAME, TOPIC_OPTION, TOPIC_STEP

#: The 8 bytes every MCAP file starts (and a complete one ends) with.
MAGIC: bytes = b"\x89MCAP0\r\n"


class NotMcapError(Exception):
    """The file is empty or does not start with the MCAP magic."""


@dataclass
class TopicStats:
    """One channel of the file."""

    topic: str
    schema: str  # schema name, e.g. foxglove.FrameTransforms ("" for schemaless)
    encoding: str  # message encoding: protobuf, json
    count: int = 0


@dataclass
class OptionSpan:
    """One option run, from /hrl/option (and /hrl/step for a run that the file cuts off)."""

    option: str
    option_id: int
    start: int  # episode step count when it started
    first: int  # first step it took (as EpisodeResult.timeline counts them)
    last: int  # last step it took
    reason: Optional[str] = None  # None: the file ends before the option does


@dataclass
class McapReport:
    """What a front-to-back read of an episode file found."""

    path: Path
    size: int
    complete: bool = False
    """The footer and closing magic were read: the writer finished the file."""
    stopped: Optional[str] = None
    """Why reading stopped early (None for a complete file)."""
    chunks: int = 0
    """Chunks read whole."""
    profile: str = ""
    library: str = ""
    topics: dict[str, TopicStats] = field(default_factory=dict)
    messages: int = 0
    start_ns: Optional[int] = None
    end_ns: Optional[int] = None
    steps: int = 0
    """The last step found on /hrl/step."""
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    options: list[OptionSpan] = field(default_factory=list)
    parts: list[OptionSpan] = field(default_factory=list)
    """The parts of compound options ("pick_place@cereal/reach", ...), from /hrl/option's part events."""

    @property
    def truncated(self) -> bool:
        return not self.complete

    @property
    def duration_s(self) -> float:
        if self.start_ns is None or self.end_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) / 1e9

    def timeline(self) -> list[tuple[str, int, int, str]]:
        """(option, first step, last step, reason) per option run, like `EpisodeResult.timeline`;
        reason is "cut off" for a run that the file ends inside."""
        return [(o.option, o.first, o.last, o.reason if o.reason is not None else "cut off") for o in self.options]

    def part_timeline(self) -> list[tuple[str, int, int, str]]:
        """(option/part, first step, last step, reason) per part of a compound option, as `timeline` counts them."""
        return [(o.option, o.first, o.last, o.reason if o.reason is not None else "cut off") for o in self.parts]

    def episode(self) -> dict[str, Any]:
        """The `episode` metadata (or, in a file cut off before its end, `episode_start`), values parsed."""
        raw = self.metadata.get(METADATA_NAME) or self.metadata.get(START_METADATA_NAME) or {}
        return {k: parse_value(v) for k, v in raw.items()}


def parse_value(s: str) -> Any:
    """A metadata value back as written by `flatten_metadata`: JSON where it parses, else the string."""
    try:
        return json.loads(s)
    except ValueError:
        return s


def read_report(path: str | os.PathLike) -> McapReport:
    """Read `path` front to back without seeking (a cut-off file has no summary to seek with).

    Raises FileNotFoundError for a missing file and NotMcapError for one that is not MCAP; any
    other problem (the file ends inside a record, a chunk fails its CRC) ends the read and is
    reported in `stopped`, with everything before it kept.
    """
    path = Path(path)
    size = path.stat().st_size
    with open(path, "rb") as f:
        head = f.read(len(MAGIC))
        if not head:
            raise NotMcapError("the file is empty")
        if head != MAGIC[: len(head)]:
            raise NotMcapError(f"it starts with {head!r}, not the MCAP magic")
        rep = McapReport(path=path, size=size)
        if len(head) < len(MAGIC):
            rep.stopped = "the file ends inside the MCAP magic"
            return rep
        f.seek(0)
        _read_records(StreamReader(f, emit_chunks=True, validate_crcs=True), rep)
    return rep


class _State:
    def __init__(self) -> None:
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.open: dict[int, OptionSpan] = {}
        self.last_step: dict[int, int] = {}
        self.part: Optional[OptionSpan] = None  # the compound option's part running


def _read_records(reader: StreamReader, rep: McapReport) -> None:
    st = _State()
    try:
        for rec in reader.records:
            if isinstance(rec, Chunk):
                inner = breakup_chunk(rec, validate_crc=True)
                rep.chunks += 1
                for r in inner:
                    _take(r, rep, st)
            else:
                _take(rec, rep, st)
            if isinstance(rec, Footer):
                rep.complete = True  # the reader then checks the closing magic; failing that, below undoes it
    # A cut-off file can fail in any record parser (EndOfFile, struct.error on a short read, a zstd
    # error on half a chunk, a CRC mismatch): all mean the data ends here.
    except Exception as exc:  # noqa: BLE001
        rep.complete = False
        rep.stopped = _why(exc)
    for span in st.open.values():  # options the file ends inside
        span.last = max(st.last_step.get(span.option_id, span.start), span.start)
        span.first = span.start + 1 if span.last > span.start else span.start
        rep.options.append(span)
    rep.options.sort(key=lambda s: s.option_id)


def _why(exc: Exception) -> str:
    if isinstance(exc, (EndOfFile, struct.error, EOFError)):
        return "the file ends inside a record"
    return f"a record is cut off or corrupt ({type(exc).__name__}: {exc})"


def _take(rec: Any, rep: McapReport, st: _State) -> None:
    if isinstance(rec, Header):
        rep.profile, rep.library = rec.profile, rec.library
    elif isinstance(rec, Schema):
        st.schemas[rec.id] = rec
    elif isinstance(rec, Channel):
        st.channels[rec.id] = rec
        schema = st.schemas.get(rec.schema_id)
        rep.topics.setdefault(rec.topic, TopicStats(rec.topic, schema.name if schema else "", rec.message_encoding))
    elif isinstance(rec, Metadata):
        rep.metadata[rec.name] = dict(rec.metadata)
    elif isinstance(rec, Message):
        ch = st.channels.get(rec.channel_id)
        if ch is None:
            return
        rep.messages += 1
        rep.topics[ch.topic].count += 1
        t = rec.log_time
        rep.start_ns = t if rep.start_ns is None else min(rep.start_ns, t)
        rep.end_ns = t if rep.end_ns is None else max(rep.end_ns, t)
        if ch.topic == TOPIC_STEP:
            msg = json.loads(rec.data)
            step = int(msg.get("step", 0))
            rep.steps = max(rep.steps, step)
            oid = int(msg.get("option_id", -1))
            st.last_step[oid] = max(st.last_step.get(oid, 0), step)
        elif ch.topic == TOPIC_OPTION:
            _option_event(json.loads(rec.data), rep, st)


def _option_event(msg: dict[str, Any], rep: McapReport, st: _State) -> None:
    oid, step = int(msg["option_id"]), int(msg["step"])
    if msg["event"] == "part_start":
        st.part = OptionSpan(msg["option"], oid, step, step + 1, step)
    elif msg["event"] == "part_end":
        span = st.part or OptionSpan(msg["option"], oid, step, step + 1, step)
        span.last, span.reason = step, str(msg.get("reason"))
        span.first = min(span.first, step)
        rep.parts.append(span)
        st.part = None
    elif msg["event"] == "start":
        st.open[oid] = OptionSpan(msg["option"], oid, step, step, step)
    elif msg["event"] == "end":
        span = st.open.pop(oid, None) or OptionSpan(msg["option"], oid, step, step, step)
        n = msg.get("steps")
        n = step - span.start if n is None else int(n)
        span.first = span.start + 1 if n else span.start
        span.last = span.start + n
        span.reason = str(msg.get("reason"))
        rep.options.append(span)


def format_report(rep: McapReport) -> str:
    """The report as `hrl inspect` prints it."""
    lines = []
    state = "complete" if rep.complete else "TRUNCATED"
    lines.append(f"{rep.path}: {state} MCAP, {rep.size:,} bytes, {rep.messages:,} messages in {rep.chunks} chunks")
    if not rep.complete:
        lines.append(f"  TRUNCATED: {rep.stopped or 'no footer'}; everything before that is shown below")
    lines.append(f"  duration {rep.duration_s:.2f} s of sim time, {rep.steps} control steps")
    if rep.library:
        lines.append(f"  written by {rep.library}")
    lines.append("topics:")
    width = max((len(t) for t in rep.topics), default=0)
    swidth = max((len(s.schema) for s in rep.topics.values()), default=0)
    for t in sorted(rep.topics):
        s = rep.topics[t]
        lines.append(f"  {t:<{width}}  {s.schema:<{swidth}}  {s.encoding:<8}  {s.count:>6}")
    if METADATA_NAME not in rep.metadata:
        lines.append(f"metadata {METADATA_NAME}: missing (it is written when the episode closes)")
    # `episode_start` repeats `episode` minus the outcome: show it only where `episode` is missing
    shown = [METADATA_NAME] if METADATA_NAME in rep.metadata else [START_METADATA_NAME]
    for name in shown + [n for n in rep.metadata if n not in (START_METADATA_NAME, METADATA_NAME)]:
        if name in rep.metadata:
            lines.append(f"metadata {name}:")
            lines.extend(f"  {k}: {v}" for k, v in rep.metadata[name].items())
    lines.append("options:")
    if not rep.options:
        lines.append("  (none)")
    for o in rep.options:
        lines.append(f"  {o.option:<8} steps {o.first:>4}-{o.last:<4} {o.reason if o.reason is not None else 'cut off'}")
        for p in (p for p in rep.parts if p.option_id == o.option_id):
            part = p.option.rsplit("/", 1)[-1]
            lines.append(f"    {part:<8} steps {p.first:>4}-{p.last:<4} {p.reason}")
    if not rep.complete:
        lines.append(f"TRUNCATED: read {rep.messages:,} messages up to step {rep.steps}; what follows is lost")
    return "\n".join(lines)
