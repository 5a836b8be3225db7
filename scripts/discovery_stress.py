"""Nodes started together, against a fresh rclpy participant: how many reach its graph.

Each round creates a new rclpy participant (its first announcements go out while the nodes
start), starts GROUPS of nodes at once (the first group vehicle_plants, later ones driver_model
and drive_cycle by turns), and waits for each node's parameter services. A node counts as
missing when they are not seen within --timeout. The figures of RELIABILITY.md, "Nodes started
together", come from this script. Run it inside the loopback-only namespace, with the venv that
has rclpy, after `cargo build --release --bins`:

    scripts/in_netns.sh ~/.cache/ev_plant/venv/bin/python scripts/discovery_stress.py \\
        --rounds 25 --groups 6

Exit status 1 when a node was missing in any round.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))
from rosgraph import new_probe, node_binaries  # noqa: E402

LATER_GROUP_NODES = ("driver_model", "drive_cycle")


def start(bins, exe: str, name: str, log_dir: Path):
    log = open(log_dir / f"{name}.log", "wb")
    proc = subprocess.Popen([str(bins[exe]), "--ros-args", "-r", f"__node:={name}"],
                            stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT)
    return proc, log


def stop(children) -> None:
    """SIGTERM our own children by PID, SIGKILL what is left after 10 s."""
    for proc, _ in children:
        proc.terminate()
    for proc, log in children:
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()


def run_round(bins, groups: list[int], timeout_s: float, log_dir: Path, round_no: int):
    """[(node, seconds until its services were seen or the wait gave up, seen)] for one round."""
    from rclpy.parameter_client import AsyncParameterClient

    children = []
    results = []
    with new_probe() as observer:
        try:
            for group_no, count in enumerate(groups):
                names = [f"n{round_no}_{group_no}_{i}" for i in range(count)]
                for i, name in enumerate(names):
                    exe = "vehicle_plant" if group_no == 0 else LATER_GROUP_NODES[i % len(LATER_GROUP_NODES)]
                    children.append(start(bins, exe, name, log_dir))
                started = time.monotonic()
                for name in names:
                    seen = AsyncParameterClient(observer.node, f"/{name}").wait_for_services(timeout_sec=timeout_s)
                    results.append((name, round(time.monotonic() - started, 2), seen))
        finally:
            stop(children)
    return results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--groups", default="3,2", help="nodes started at once, group by group (default 3,2)")
    parser.add_argument("--timeout", type=float, default=15.0, help="seconds to wait for each node (default 15)")
    parser.add_argument("--log-dir", type=Path, help="keep each node's output here (default: a temporary directory)")
    args = parser.parse_args()
    groups = [int(g) for g in args.groups.split(",")]
    bins = node_binaries()
    log_dir = args.log_dir or Path(tempfile.mkdtemp(prefix="discovery_stress."))
    log_dir.mkdir(parents=True, exist_ok=True)
    failed_rounds = missing = total = 0
    slowest = 0.0
    for round_no in range(args.rounds):
        results = run_round(bins, groups, args.timeout, log_dir, round_no)
        lost = [name for name, _, seen in results if not seen]
        total += len(results)
        missing += len(lost)
        failed_rounds += bool(lost)
        slowest = max([slowest] + [t for _, t, seen in results if seen])
        print(f"round {round_no}: " + ", ".join(f"{n} {t} s{'' if s else ' MISSING'}" for n, t, s in results),
              flush=True)
    print(f"{failed_rounds} of {args.rounds} rounds with a node missing, {missing} of {total} nodes missing, "
          f"slowest node found {slowest:.2f} s after its group started; node output in {log_dir}")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
