"""Ctrl-C sent to a child inside its one long native call, however loaded the machine: the child
prints ``started`` just before the call, and the signal goes once the child has spent CPU time
after that line (its only CPU-consuming work then is the call), not after a fixed sleep."""

from __future__ import annotations

import os
import signal
import subprocess
import time


def cpu_s(pid: int) -> float:
    """User + system CPU time of process `pid` so far [s]."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def interrupt_in_call(argv: list[str], inside_cpu_s: float = 0.3) -> tuple[subprocess.CompletedProcess, float]:
    """Run `argv`, SIGINT it after `inside_cpu_s` of CPU past its ``started`` line, and wait for
    it: the finished child (return code, stdout, stderr) and the monotonic time of the signal.
    The child is killed if anything here fails, so none is left behind."""
    child = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "started", child.stderr.read()
        started_cpu_s = cpu_s(child.pid)
        deadline = time.monotonic() + 60
        while cpu_s(child.pid) < started_cpu_s + inside_cpu_s and time.monotonic() < deadline:
            time.sleep(0.02)
        assert child.poll() is None
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    return subprocess.CompletedProcess(argv, child.returncode, out, err), sent
