"""Shared fixtures for ev_plant's Python (rclpy) tests.

Run through ``scripts/test_python.sh``, which sets up the venv (``scripts/setup_python.sh``) and runs
pytest inside ``scripts/in_netns.sh`` (a network namespace with only ``lo``).

* ``repo_root``, ``venv_python``: where things are; children are started with ``venv_python``.
* ``spawn``: start a child process with a hard timeout; every child is killed by its PID (its process
  group) at teardown, so no test leaves processes behind or hangs on one.
* ``@pytest.mark.dds`` (or the ``dds_netns`` fixture): the test opens DDS; it refuses to run unless
  the process is in a network namespace whose only interface is ``lo``.
* ``rclpy_context``: an initialised rclpy context for the test, shut down afterwards.
* Every test gets a default ``pytest.mark.timeout`` (pytest-timeout) of ``DEFAULT_TEST_TIMEOUT_S``.
* A failed test's report ends with every child it spawned: alive or its exit status, and the tail
  of its output (a DDS wait that times out says nothing about the node it waited for otherwise).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_TEST_TIMEOUT_S = 120
DEFAULT_CHILD_TIMEOUT_S = 60.0
# Lines of each child's stdout and stderr a failed test's report shows.
FAILURE_TAIL_LINES = 40


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers",
        "dds: opens DDS; runs only inside a network namespace with only lo (scripts/in_netns.sh)",
    )


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call):
    outcome = yield
    report = outcome.get_result()
    # The call phase's report is made before the spawn fixture's teardown kills the children, so
    # whether each one was still running is still true here.
    if report.failed and report.when in ("setup", "call"):
        for child in getattr(item, "ev_plant_children", ()):
            report.sections.append((f"child {child.name}", child.summary(FAILURE_TAIL_LINES)))


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(DEFAULT_TEST_TIMEOUT_S))


# --- where things are --------------------------------------------------------------------------


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO_ROOT


@pytest.fixture(scope="session")
def venv_python() -> Path:
    """The interpreter of the ev_plant venv (the one running pytest under test_python.sh)."""
    venv = Path(os.environ.get("EV_PLANT_VENV", REPO_ROOT / ".venv"))
    candidate = venv / "bin" / "python"
    if Path(sys.prefix).resolve() == venv.resolve() or not candidate.exists():
        # pytest runs in the venv (the normal case), or the venv lives elsewhere: use ourselves.
        candidate = Path(sys.executable)
    return candidate


# --- network namespace check -------------------------------------------------------------------


def net_interfaces() -> tuple[list[str], list[str]]:
    """Interfaces seen in /sys/class/net and in /proc/self/net/dev (the kernel's per-namespace view;
    /sys/class/net shows the namespace that mounted /sys, so both must agree)."""
    sys_ifaces = sorted(os.listdir("/sys/class/net"))
    with open("/proc/self/net/dev") as fh:
        proc_ifaces = sorted(line.split(":", 1)[0].strip() for line in fh.readlines()[2:])
    return sys_ifaces, proc_ifaces


def loopback_only_problem() -> str | None:
    """None when this process is in a namespace with only lo (and lo up), else what is wrong."""
    try:
        sys_ifaces, proc_ifaces = net_interfaces()
    except OSError as exc:
        return f"cannot read the network interfaces: {exc}"
    if sys_ifaces != ["lo"] or proc_ifaces != ["lo"]:
        return (
            f"network interfaces other than lo are visible (/sys/class/net: {sys_ifaces}, "
            f"/proc/self/net/dev: {proc_ifaces})"
        )
    try:
        flags = int(Path("/sys/class/net/lo/flags").read_text().strip(), 16)
    except (OSError, ValueError) as exc:
        return f"cannot read lo's flags: {exc}"
    if not flags & 0x1:
        return "lo is down"
    return None


def require_loopback_only() -> None:
    problem = loopback_only_problem()
    if problem is not None:
        pytest.fail(
            f"refusing to open DDS outside a loopback-only network namespace: {problem}. "
            "Run through scripts/test_python.sh or scripts/in_netns.sh.",
            pytrace=False,
        )


@pytest.fixture
def dds_netns() -> dict[str, str]:
    """Refuse unless in a loopback-only namespace; return the ROS variables in force."""
    require_loopback_only()
    os.environ.setdefault("ROS_LOCALHOST_ONLY", "1")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return {k: v for k, v in os.environ.items() if k.startswith("ROS_")}


def pytest_runtest_setup(item: pytest.Item) -> None:
    if item.get_closest_marker("dds") is not None:
        require_loopback_only()


@pytest.fixture
def rclpy_context(dds_netns):
    """A fresh, initialised rclpy Context for one test; shut down at teardown."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        if context.ok():
            rclpy.shutdown(context=context)


# --- child processes ---------------------------------------------------------------------------


class Child:
    """A child process in its own process group, with a hard deadline.

    Output goes to files (no pipe can fill up and block the child). A watchdog kills the child's
    process group when the deadline passes, whether or not anyone is waiting on it.
    """

    def __init__(self, args, *, timeout: float, log_dir: Path, name: str, **popen_kw):
        self.args = [str(a) for a in args]
        self.name = name
        self.timeout = timeout
        self.stdout_path = log_dir / f"{name}.stdout"
        self.stderr_path = log_dir / f"{name}.stderr"
        self.timed_out = False
        self._stdout = open(self.stdout_path, "wb")
        self._stderr = open(self.stderr_path, "wb")
        self.proc = subprocess.Popen(
            self.args,
            stdin=subprocess.DEVNULL,
            stdout=self._stdout,
            stderr=self._stderr,
            start_new_session=True,  # pgid == pid: kill(-pid) reaches its children too
            **popen_kw,
        )
        self.pid = self.proc.pid
        self._watchdog = threading.Timer(timeout, self._expire)
        self._watchdog.daemon = True
        self._watchdog.start()

    def _expire(self) -> None:
        if self.proc.poll() is None:
            self.timed_out = True
            self.kill()

    def kill(self, grace_s: float = 3.0) -> None:
        """SIGTERM the child's process group, then SIGKILL after grace_s; by PID only."""
        for sig, wait_s in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 5.0)):
            if self.proc.poll() is not None:
                break
            try:
                os.killpg(self.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(timeout=wait_s)
            except subprocess.TimeoutExpired:
                pass
        # The leader may be gone while others in its group live on.
        try:
            os.killpg(self.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass

    def wait(self, timeout: float | None = None) -> int:
        """Wait for exit (at most `timeout`, default: the rest of the deadline); on expiry kill
        the child and fail the test with its output."""
        try:
            rc = self.proc.wait(timeout=timeout if timeout is not None else self.timeout)
        except subprocess.TimeoutExpired:
            self.timed_out = True
            self.kill()
            pytest.fail(f"{self.name} (pid {self.pid}) did not finish in time\n{self.output()}")
        if self.timed_out:
            pytest.fail(f"{self.name} (pid {self.pid}) killed at its {self.timeout} s deadline\n{self.output()}")
        return rc

    def stdout(self) -> str:
        self._stdout.flush()
        return self.stdout_path.read_text(errors="replace")

    def stderr(self) -> str:
        self._stderr.flush()
        return self.stderr_path.read_text(errors="replace")

    def output(self) -> str:
        return f"--- {self.name} stdout ---\n{self.stdout()}--- {self.name} stderr ---\n{self.stderr()}"

    def summary(self, tail_lines: int) -> str:
        """Pid, running or exit status, and the last `tail_lines` of stdout and of stderr."""
        rc = self.proc.poll()
        state = "still running" if rc is None else f"exited with status {rc}"
        if self.timed_out:
            state += f" (killed at its {self.timeout} s deadline)"
        parts = [f"{' '.join(self.args)}\npid {self.pid}, {state}"]
        for stream, text in (("stdout", self.stdout()), ("stderr", self.stderr())):
            lines = text.splitlines()
            shown = "\n".join(lines[-tail_lines:])
            parts.append(f"--- {stream}, last {min(len(lines), tail_lines)} of {len(lines)} lines ---\n{shown}")
        return "\n".join(parts)

    def close(self) -> None:
        self._watchdog.cancel()
        self.kill()
        self._stdout.close()
        self._stderr.close()


@pytest.fixture
def spawn(tmp_path: Path, request: pytest.FixtureRequest):
    """Factory: spawn(args, timeout=60.0, name=None, **popen_kw) -> Child.

    The child inherits the environment (ROS_DOMAIN_ID etc.) unless env= is given. Every child is
    killed by PID (its process group) at teardown.
    """
    children: list[Child] = []
    request.node.ev_plant_children = children  # read by pytest_runtest_makereport on failure

    def _spawn(args, *, timeout: float = DEFAULT_CHILD_TIMEOUT_S, name: str | None = None, **popen_kw) -> Child:
        child = Child(
            args,
            timeout=timeout,
            log_dir=tmp_path,
            name=name or f"child{len(children)}",
            **popen_kw,
        )
        children.append(child)
        return child

    yield _spawn
    for child in children:
        child.close()


def wait_for(predicate, timeout: float, interval: float = 0.05) -> bool:
    """Poll predicate() until it is true or timeout seconds pass; returns its last value."""
    deadline = time.monotonic() + timeout
    while True:
        if predicate():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(interval)
