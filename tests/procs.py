"""Process helpers for the tests that check no child process outlives a command (Linux)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

__all__ = ["child_pids", "serve_until_ctrl_c"]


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


def serve_until_ctrl_c(
    argv: list[str], cwd: Path, *, name: str, timeout: float = 60.0
) -> tuple[int, str, str, list[int]]:
    """Run ``python -m macpherson ARGV`` (a live viewer), wait for its line
    ``<name>: serving URL``, fetch the page (it must be meshcat's), then send it Ctrl-C
    (SIGINT) and wait for it.

    Returns:
        Its exit status, stdout, stderr and the pids of its children while it served (the
        server: exactly one).
    """
    proc = subprocess.Popen(
        [sys.executable, "-m", "macpherson", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
    )
    try:
        url = None
        deadline = time.monotonic() + timeout
        pattern = re.escape(name) + r": serving (http://127\.0\.0\.1:\d+/static/)"
        while url is None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            m = re.search(pattern, line)
            url = m.group(1) if m else None
        assert url, proc.stderr.read()
        with urllib.request.urlopen(url, timeout=10) as page:
            assert b"MeshCat" in page.read()
        servers = child_pids(proc.pid)
        assert len(servers) == 1
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, out, err, servers
