"""The one time-series type of DDArm: a run as arrays, from ``simulate`` or a bag.

Row k is tick k (t_k = k * period), k = 0..N. Per joint (N+1, 6) arrays:
``position``/``velocity`` the encoder and velocity-circuit readings at t_k;
``true_*`` the ground truth; ``reference_*`` theta_r, theta'_r at t_k;
``voltage`` the servo command u_k held over [t_k, t_k+1) and ``torque`` the mean
motor torque over that period (NaN in the last row, which has no next period);
``feedforward`` u_ff and ``brake``/``saturated`` flags of the servo at tick k.
Metrics and figures take a Tape, so in-process runs and recorded runs never fork.

A tape too long to hold is written as it is made (``TapeStream``): one ``.npy`` file per
field in a directory, each filled chunk by chunk, which ``Tape.open`` maps back without
reading it into memory; the stream also keeps the first rows and a decimated copy of
the whole run in memory, for the report's metrics and figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

JOINT_FIELDS = (
    "position",
    "velocity",
    "true_position",
    "true_velocity",
    "reference_position",
    "reference_velocity",
    "voltage",
    "torque",
    "feedforward",
    "brake",
    "saturated",
)


@dataclass(frozen=True)
class Tape:
    time_s: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    true_position: np.ndarray
    true_velocity: np.ndarray
    reference_position: np.ndarray
    reference_velocity: np.ndarray
    voltage: np.ndarray
    torque: np.ndarray
    feedforward: np.ndarray
    brake: np.ndarray
    saturated: np.ndarray
    joint_names: tuple[str, ...] = ("joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6")

    def __post_init__(self) -> None:
        n = self.time_s.shape[0]
        for name in JOINT_FIELDS:
            arr = getattr(self, name)
            if arr.shape != (n, 6):
                raise ValueError(f"tape.{name}.shape={arr.shape}, expected ({n}, 6)")

    @property
    def num_rows(self) -> int:
        return self.time_s.shape[0]

    def save(self, path: Path | str) -> None:
        np.savez_compressed(
            path,
            joint_names=np.array(self.joint_names),
            **{f.name: getattr(self, f.name) for f in fields(self) if f.name != "joint_names"},
        )

    @staticmethod
    def open(directory: Path | str) -> Tape:
        """A streamed tape (``TapeStream``'s directory), its arrays mapped read-only from
        the files: rows are read from disk when used."""
        directory = Path(directory)
        names = tuple((directory / "joint_names.txt").read_text().split())
        return Tape(**{name: np.load(directory / f"{name}.npy", mmap_mode="r") for name in FIELDS}, joint_names=names)

    def rows(self, start: int, stop: int, step: int = 1) -> Tape:
        """Rows start..stop-1 (every ``step``-th) as a tape in memory."""
        return Tape(
            **{name: np.array(getattr(self, name)[start:stop:step]) for name in FIELDS}, joint_names=self.joint_names
        )

    @staticmethod
    def load(path: Path | str) -> Tape:
        if Path(path).is_dir():
            return Tape.open(path)
        with np.load(path) as z:
            data = {k: z[k] for k in z.files}
        names = tuple(str(x) for x in data.pop("joint_names"))
        return Tape(**data, joint_names=names)


class TapeBuilder:
    """Fills a Tape row by row (used by ``simulate``)."""

    def __init__(self, num_rows: int) -> None:
        self.n = num_rows
        self.time_s = np.full(num_rows, np.nan)
        self.cols = {name: np.full((num_rows, 6), np.nan) for name in JOINT_FIELDS}

    def row(self, k: int, **values) -> None:
        for name, value in values.items():
            if name == "time_s":
                self.time_s[k] = value
            else:
                self.cols[name][k] = value

    def rows(self, k: int, **blocks: np.ndarray) -> None:
        """Rows k .. k + len - 1 at once, a block (len x 6, or len for time_s) per field."""
        for name, block in blocks.items():
            (self.time_s if name == "time_s" else self.cols[name])[k : k + len(block)] = block

    def clear(self) -> None:
        """Every row unset again (NaN), the arrays kept."""
        self.time_s.fill(np.nan)
        for col in self.cols.values():
            col.fill(np.nan)

    def build(self) -> Tape:
        return Tape(self.time_s, **self.cols)  # type: ignore[arg-type]  # cols: the joint fields only


#: every array field of a tape
FIELDS = ("time_s", *JOINT_FIELDS)
#: a streamed tape keeps this many first rows in memory (65.5 s at 1 kHz, 35 MB): the
#: report's metrics are computed over them, and a run no longer than that is a whole tape
HEAD_ROWS = 65_536
#: and every k-th row of the run, k chosen so that at most this many rows are kept: what
#: the report's figures plot (a figure is 1000-2000 pixels wide)
FIGURE_ROWS = 4_000
#: rows written to the files at a time (8192 x 67 float64 = 4.4 MB)
CHUNK_ROWS = 8_192
#: bytes a tape takes per row: time and eleven per-joint fields, float64
BYTES_PER_ROW = (1 + len(JOINT_FIELDS) * 6) * 8


class TapeStream:
    """Fills a tape row by row as ``TapeBuilder`` does, in bounded memory: full chunks go
    to ``directory``/<field>.npy (each file's header states the run's shape; ``close``
    rewrites it with the rows actually written, so a run stopped early is a shorter,
    readable tape). Rows must come in order (row k complete before row k + 1 starts)."""

    def __init__(
        self,
        directory: Path | str,
        num_rows: int,
        joint_names: tuple[str, ...],
        chunk_rows: int | None = None,
        head_rows: int | None = None,
        figure_rows: int | None = None,
    ) -> None:
        chunk_rows, head_rows = chunk_rows or CHUNK_ROWS, head_rows or HEAD_ROWS
        figure_rows = figure_rows or FIGURE_ROWS
        self.directory = Path(directory)
        self.directory.mkdir(parents=True)
        (self.directory / "joint_names.txt").write_text("\n".join(joint_names) + "\n")
        self.n, self.joint_names, self.chunk_rows = num_rows, joint_names, chunk_rows
        self.head = TapeBuilder(min(head_rows, num_rows))
        self.stride = max(1, math.ceil(num_rows / figure_rows))
        self.decimated = TapeBuilder(len(range(0, num_rows, self.stride)))
        self.chunk = TapeBuilder(chunk_rows)
        self.chunk_start = 0
        self.written = 0
        self.last = -1  # the last row begun
        self.files = {name: open(self.directory / f"{name}.npy", "wb") for name in FIELDS}
        for name, f in self.files.items():
            self._header(name, f, num_rows)

    @staticmethod
    def _header(name: str, f, rows: int) -> None:
        """The .npy header (numpy pads the row count for a rewrite in place)."""
        shape = (rows,) if name == "time_s" else (rows, 6)
        f.seek(0)
        np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": shape})

    def row(self, k: int, **values) -> None:
        if k - self.chunk_start >= self.chunk_rows:
            self._flush(self.chunk_rows)
        self.chunk.row(k - self.chunk_start, **values)
        self.last = k

    def rows(self, k: int, **blocks: np.ndarray) -> None:
        """Rows k .. k + len - 1 at once (as ``TapeBuilder.rows``), split at the chunks."""
        count = len(next(iter(blocks.values())))
        done = 0
        while done < count:
            at = k + done - self.chunk_start
            if at >= self.chunk_rows:
                self._flush(self.chunk_rows)
                continue
            take = min(count - done, self.chunk_rows - at)
            self.chunk.rows(at, **{name: block[done : done + take] for name, block in blocks.items()})
            done += take
            self.last = k + done - 1

    def _flush(self, rows: int) -> None:
        """The chunk's first ``rows`` rows to the files, the head and the decimated copy."""
        k = np.arange(self.chunk_start, self.chunk_start + rows)
        chunk = {"time_s": self.chunk.time_s[:rows], **{name: col[:rows] for name, col in self.chunk.cols.items()}}
        for name, f in self.files.items():
            f.write(np.ascontiguousarray(chunk[name]).tobytes())
        for target, keep, at in (
            (self.head, k < self.head.n, k),
            (self.decimated, k % self.stride == 0, k // self.stride),
        ):
            if keep.any():
                target.time_s[at[keep]] = chunk["time_s"][keep]
                for name in JOINT_FIELDS:
                    target.cols[name][at[keep]] = chunk[name][keep]
        self.written = self.chunk_start + rows
        self.chunk_start += rows
        self.chunk.clear()

    def close(self) -> None:
        """Write what is left (up to the last row begun); every file's header then states
        the rows written."""
        if not self.files:
            return
        if self.last >= self.chunk_start:
            self._flush(self.last + 1 - self.chunk_start)
        for name, f in self.files.items():
            end = f.tell()
            self._header(name, f, self.written)
            f.seek(end)
            f.close()
        self.files = {}

    def build(self) -> StreamedTape:
        self.close()
        return StreamedTape(self.directory, self.written, self.head.build(), self.decimated.build(), self.stride)


@dataclass(frozen=True)
class StreamedTape:
    """What a ``TapeStream`` leaves: the files, and in memory the first rows and every
    ``stride``-th row of the run."""

    directory: Path
    num_rows: int
    head: Tape
    decimated: Tape
    stride: int

    def open(self) -> Tape:
        return Tape.open(self.directory)
