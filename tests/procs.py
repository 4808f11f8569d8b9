"""Process helpers for the tests that check no child process outlives a command (Linux)."""

from __future__ import annotations

import os

__all__ = ["child_pids"]


def child_pids(pid: int) -> list[int]:
    """Processes whose parent is ``pid``, from ``/proc`` (a process that ends while it is
    read is skipped)."""
    kids = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    if int(fh.read().rpartition(")")[2].split()[1]) == pid:
                        kids.append(int(d))
            except OSError:
                pass
    return kids
