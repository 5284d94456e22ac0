"""Errors that reach the user as one clear message and a non-zero exit."""
from __future__ import annotations


class CaseError(Exception):
    """Bad input in a case: names the file, the key and what would be valid."""

    def __init__(self, file: str, key: str | None, message: str):
        self.file, self.key, self.message = file, key, message
        where = f"{file}" + (f", key '{key}'" if key else "")
        super().__init__(f"{where}: {message}")


class RunFailure(Exception):
    """A run stopped because the solution became invalid (blow-up, NaN, lost particles)."""

    def __init__(self, step: int, time: float, reason: str, dump: str | None = None):
        self.step, self.time, self.reason, self.dump = step, time, reason, dump
        msg = f"run stopped at step {step}, time {time:.6g} s: {reason}"
        if dump:
            msg += f" (offending particles written to {dump})"
        super().__init__(msg)


class RunInterrupted(Exception):
    """A run stopped by a signal (Ctrl-C, SIGTERM) after it wrote its current state."""

    def __init__(self, signal_name: str, signum: int, step: int, time: float, directory: str):
        self.signal_name, self.signum, self.step, self.time, self.directory = (
            signal_name, signum, step, time, directory)
        super().__init__(f"{signal_name} received: stopped after step {step} at t = {time:.9g} s; the state is in "
                         f"time directory {directory} (resume with startFrom latestTime in system/controlDict)")
