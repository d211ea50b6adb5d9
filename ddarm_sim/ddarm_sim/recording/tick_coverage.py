"""Which ticks of the per-tick topics a recording holds (ROS-free).

Every per-tick message of the graph starts with its stamp (std_msgs/Header.stamp, or
rosgraph_msgs/Clock.clock): in CDR, after the 4-byte encapsulation header, an int32 sec
and a uint32 nanosec. The recorder feeds each message's bytes here, and at the end
reports the ticks missing between the first and the last seen (best-effort topics can
drop a message under load), and the repeats (the lockstep plant re-sends a state when a
command is late).
"""

from __future__ import annotations

from dataclasses import dataclass

from ddarm_control.ticks import cdr_stamp_ns as stamp_ns  # noqa: F401 (the recorder's name for it)

#: how the summary of a recording with holes begins
MISSING = "ticks MISSING in the bag"


@dataclass
class TopicTicks:
    """Constant memory: ticks arrive in order (lockstep), a repeat is the tick just seen."""

    first: int
    last: int
    missing: int = 0
    repeats: int = 0
    late: int = 0  # older than the last one seen (out of order; counted missing)


class TickCoverage:
    def __init__(self, period_ns: int) -> None:
        if period_ns <= 0:
            raise ValueError(f"period_ns must be > 0, got {period_ns}")
        self.period_ns = period_ns
        self.topics: dict[str, TopicTicks] = {}

    def add(self, topic: str, stamp: int) -> None:
        """A message of ``topic`` stamped ``stamp`` (ns; the recorder's ``stamp_ns`` of its
        bytes, when they hold one)."""
        tick = stamp // self.period_ns
        t = self.topics.get(topic)
        if t is None:
            self.topics[topic] = TopicTicks(tick, tick)
        elif tick == t.last:
            t.repeats += 1
        elif tick > t.last:
            t.missing += tick - t.last - 1
            t.last = tick
        else:
            t.late += 1

    def span(self) -> tuple[int, int] | None:
        """The first and the last tick seen of any per-tick topic (None: no message yet)."""
        if not self.topics:
            return None
        return min(t.first for t in self.topics.values()), max(t.last for t in self.topics.values())

    @property
    def complete(self) -> bool:
        """Whether every topic has every tick from its first to its last, and one at least."""
        return bool(self.topics) and not any(t.missing for t in self.topics.values())

    def summary(self) -> str:
        """One line: complete over which ticks, or what is missing where."""
        if not self.topics:
            return "no per-tick messages"
        missing = {n: t.missing for n, t in sorted(self.topics.items()) if t.missing}
        late = sum(t.late for t in self.topics.values())
        first = min(t.first for t in self.topics.values())
        last = max(t.last for t in self.topics.values())
        repeats = sum(t.repeats for t in self.topics.values())
        extra = f", {late} out of order" if late else ""
        if missing:
            return f"{MISSING}: {missing} (ticks {first}..{last}; {repeats} repeats{extra})"
        return f"every tick {first}..{last} of {len(self.topics)} per-tick topics recorded ({repeats} repeats{extra})"
