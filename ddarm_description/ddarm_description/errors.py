"""One exception root for DDArm (and one warning root); subclasses carry the data that explain them."""

from __future__ import annotations


class DDArmError(Exception):
    """Root of every error DDArm raises on purpose."""


class ConfigError(DDArmError, ValueError):
    """A data or scenario file is malformed: names the file and the key path."""

    def __init__(self, source: str, key: str, reason: str) -> None:
        self.source = source
        self.key = key if key.isprintable() else repr(key)[1:-1]  # a key with a newline stays on the line
        self.reason = " ".join(reason.split())  # one line: a YAML parser's message spans several
        super().__init__(f"{source}: {self.key}: {self.reason}")


class InvariantError(ConfigError):
    """A physical identity of the data (e.g. eq. 9's K* = Ka*Kt/R) does not hold."""


class DDArmWarning(UserWarning):
    """Root of DDArm's warnings: something was done, with a caveat the user must see
    (``ddarm`` prints each as one line ``ddarm: warning: ...``)."""
