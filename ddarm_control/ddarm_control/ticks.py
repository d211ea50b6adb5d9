"""The tick clock of every run: tick k is simulated time t_k = k * period (ROS-free).

One place decodes times into ticks, for every node and tool:
  ``period_ns(rate_hz)``   the control period in integer nanoseconds (1 kHz: 1 000 000);
  ``ticks_in(seconds)``    a duration in ticks, rounded to the nearest (scenario times);
  ``exact(ns)``            the tick whose time is exactly ns, or None (a message stamped
                           between ticks is not a tick's: it is refused);
  ``at_or_before(ns)``     the last tick that has begun at time ns (a user's "now");
  ``tick_of(stamp)``       ``exact`` of a builtin_interfaces/Time (a message's header stamp).
``stamp_ns(stamp)`` is a stamp's time in integer nanoseconds, ``cdr_stamp_ns(bytes)`` a
serialized message's leading stamp (None where the bytes hold none).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

_LE = struct.Struct("<iI")
_BE = struct.Struct(">iI")


def cdr_stamp_ns(cdr: bytes) -> int | None:
    """The leading stamp of a serialized message (CDR, either byte order): every
    per-tick message of the graph starts with one (std_msgs/Header.stamp or
    rosgraph_msgs/Clock.clock): after the 4-byte encapsulation header, an int32 sec and a
    uint32 nanosec. None when the bytes hold no valid time: too short, a negative second
    or nanosec beyond a second (what a malformed message, or another type's, gives)."""
    if len(cdr) < 12:
        return None
    sec, nanosec = (_LE if cdr[1] & 1 else _BE).unpack_from(cdr, 4)
    if sec < 0 or nanosec >= 1_000_000_000:
        return None
    return sec * 1_000_000_000 + nanosec


def stamp_ns(stamp) -> int:
    """A builtin_interfaces/Time (anything with sec and nanosec) in integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def period_ns(rate_hz: float) -> int:
    """The control period in nanoseconds, rounded (the one rounding of the rate)."""
    if not rate_hz > 0:
        raise ValueError(f"control rate must be > 0 Hz, got {rate_hz}")
    return int(round(1e9 / rate_hz))


@dataclass(frozen=True)
class TickClock:
    period_ns: int

    def __post_init__(self) -> None:
        if self.period_ns <= 0:
            raise ValueError(f"period_ns must be > 0, got {self.period_ns}")

    @classmethod
    def from_rate(cls, rate_hz: float) -> TickClock:
        return cls(period_ns(rate_hz))

    @property
    def period_s(self) -> float:
        return self.period_ns * 1e-9

    def ns(self, tick: int) -> int:
        return tick * self.period_ns

    def seconds(self, tick: int) -> float:
        return tick * self.period_ns * 1e-9

    def ticks_in(self, seconds: float) -> int:
        return int(round(seconds * 1e9 / self.period_ns))

    def exact(self, ns: int) -> int | None:
        tick, rest = divmod(ns, self.period_ns)
        return tick if rest == 0 else None

    def at_or_before(self, ns: int) -> int:
        return ns // self.period_ns

    def tick_of(self, stamp) -> int | None:
        """``exact`` of a stamp (anything with sec and nanosec), in one call: the servos
        ask it of every state."""
        tick, rest = divmod(stamp.sec * 1_000_000_000 + stamp.nanosec, self.period_ns)
        return tick if rest == 0 else None
