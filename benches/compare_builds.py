"""Two builds of ev_plant measured against each other, rounds interleaved (old, new, old, new …)
so that load from other processes hits both alike: `simulate`'s own steps per second
(`steps / wall_time_s` of its --json summary, WLTC 3b at dt = 1 ms: 1.8 M steps) and criterion's
model-step and whole-cycle benchmarks (benches/step.rs, the wall and the thread-CPU clock).

    python3 benches/compare_builds.py --old OLD_DIR --new NEW_DIR [--rounds 5] [--update FILE]

Each DIR holds `ev_plant` and `step` (the criterion binary: `cargo bench --no-run --bench step`
prints its path; copy it there). Prints one JSON object of medians and new/old ratios; --update
rewrites the block between <!-- compare_builds: begin/end --> of FILE with a table.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from marked import load_text, report

CRITERION = [
    "step/model_1000_steps",
    "cpu_step/model_1000_steps",
    "wltc_class3b/run_dt_0.01",
    "cpu_wltc_class3b/run_dt_0.01",
]
UNITS = {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}


def simulate_steps_per_s(build: Path) -> float:
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "s.json"
        cmd = [str(build / "ev_plant"), "simulate", "--dt", "0.001", "--json", str(out), "-q"]
        subprocess.run(cmd, check=True)
        s = json.loads(out.read_text())
        return s["steps"] / s["wall_time_s"]


def criterion_s(build: Path, bench: str, measurement_s: int) -> float:
    """The median estimate criterion prints for one benchmark [s per iteration]."""
    with tempfile.TemporaryDirectory() as d:  # criterion writes target/criterion under its cwd
        cmd = [str(build / "step"), "--bench", "--noplot", "--warm-up-time", "1",
               "--measurement-time", str(measurement_s), f"^{re.escape(bench)}$"]
        text = subprocess.run(cmd, check=True, cwd=d, capture_output=True, text=True).stdout
    m = re.search(r"time:\s+\[([^\]]+)\]", text)
    # "[low unit mid unit high unit]"; the CPU clock's units read "µs cpu".
    words = [w for w in m.group(1).split() if w != "cpu"] if m else []
    if len(words) != 6:
        sys.exit(f"{bench}: no time in criterion's output:\n{text}")
    return float(words[2]) * UNITS[words[3]]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", type=Path, required=True)
    ap.add_argument("--new", type=Path, required=True)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--measurement-s", type=int, default=2)
    ap.add_argument("--label-old", default="old")
    ap.add_argument("--label-new", default="new")
    ap.add_argument("--update", type=Path)
    args = ap.parse_args()
    load_start = os.getloadavg()
    sims = {"old": [], "new": []}
    crit = {b: {"old": [], "new": []} for b in CRITERION}
    for _ in range(args.rounds):
        for side in ("old", "new"):
            sims[side].append(simulate_steps_per_s(getattr(args, side)))
        for bench in CRITERION:
            for side in ("old", "new"):
                crit[bench][side].append(criterion_s(getattr(args, side), bench, args.measurement_s))
    med = statistics.median
    out = {
        "rounds": args.rounds,
        "simulate_steps_per_s": {k: med(v) for k, v in sims.items()},
        "simulate_new_over_old_per_round": [n / o for o, n in zip(sims["old"], sims["new"])],
        "criterion_s": {b: {k: med(v) for k, v in sides.items()} for b, sides in crit.items()},
        "loadavg_at_start": load_start,
        "loadavg_at_end": os.getloadavg(),
    }
    report(out, args.update, "compare_builds", lambda: table(out, args))
    return 0


def table(out: dict, args: argparse.Namespace) -> str:
    s = out["simulate_steps_per_s"]
    rows = [
        (
            "`simulate` WLTC 3b at dt = 1 ms, steps / `wall_time_s`",
            f"{s['old'] / 1e6:.2f} M/s",
            f"{s['new'] / 1e6:.2f} M/s",
            f"{(s['new'] / s['old'] - 1) * 100:+.1f} % (rounds: "
            + ", ".join(f"{(r - 1) * 100:+.1f}" for r in out["simulate_new_over_old_per_round"])
            + ")",
        )
    ]
    for bench, sides in out["criterion_s"].items():
        per = 1000 if "model_1000_steps" in bench else 180_000
        o, n = per / sides["old"], per / sides["new"]
        rows.append((f"criterion `{bench}`, steps/s", f"{o / 1e6:.2f} M/s", f"{n / 1e6:.2f} M/s",
                     f"{(n / o - 1) * 100:+.1f} %"))
    lines = [
        f"`benches/compare_builds.py --rounds {args.rounds}`: {args.label_old} against "
        f"{args.label_new}, medians of {args.rounds} interleaved rounds (criterion: "
        f"{args.measurement_s} s of measurement a benchmark a round); load average "
        f"{load_text(out['loadavg_at_start'])} at the start, {load_text(out['loadavg_at_end'])} at the end.",
        "",
        f"| what | {args.label_old} | {args.label_new} | new against old |",
        "| --- | --- | --- | --- |",
    ]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
