"""The progress lines of the long commands (a bar on a terminal, a line a while
elsewhere) and their closing line."""

from __future__ import annotations

import time


def progress_bar(label: str, tty: bool):
    """``progress(k, n)``: k of n done, shown in place on a terminal, a line each tenth
    when piped."""
    shown = [-1]

    def show(k: int, n: int) -> None:
        if tty:
            if k == n or k % 1000 == 0:
                print(f"\r{label} {k / max(n, 1):5.1%}", end="\n" if k == n else "", flush=True)
        elif (tenth := 10 * k // max(n, 1)) > shown[0]:
            shown[0] = tenth
            print(f"{label} {k / max(n, 1):5.1%}", flush=True)

    return show


#: a run with more ticks than this shows the progress of its reference's check (about 5 s
#: of it at 5 us a tick: check_reference_limits)
CHECK_PROGRESS_TICKS = 1_000_000


def check_progress(command: str, tty: bool):
    """The progress of the reference's check, for a run long enough to make it felt."""
    show = progress_bar(f"[{command}] checking the reference's limits:", tty)
    return lambda k, n: show(k, n) if n > CHECK_PROGRESS_TICKS else None


def done_line(scenario, t0: float, tty: bool) -> None:
    print(
        f"{chr(13) if tty else ''}[simulate] {scenario.name}: {scenario.duration_s:g} s simulated in "
        f"{time.monotonic() - t0:.1f} s wall"
    )
