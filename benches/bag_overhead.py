"""What writing a bag costs `ev_plant simulate` (at most 2x at 100 Hz), and the floors
under that cost on this machine.

Runs, interleaved round by round so that load from other processes hits all alike:
  plain        simulate --cycle wltc_class3b -q                       (dt 10 ms, 180 000 steps)
  bag          ... --bag DIR                                          (100 Hz, 10 topics, default zstd level)
  bag_l1 ...   ... --bag DIR --bag-zstd-level L                       (other levels, for the choice)
  bag_10hz     ... --bag DIR --bag-rate-hz 10
each timed by the kernel (os.wait4: wall, user+sys CPU) and by simulate's own --json wall_time_s
(the run without process start-up; with --bag it includes finishing the bag).
Floors, from the bag written at the default level: its uncompressed chunk bytes (MCAP records),
a memcpy of those bytes (Python bytearray copy), and `zstd -b` (the zstd CLI, one thread, 1 MiB
blocks as the chunks) on them at each level.

Usage: bag_overhead.py --bin target/release/ev_plant [--runs 5] [--levels -1 1 -3 -5]
                       [--update benches/sections/bags.md]
--update replaces the text between the markers <!-- bag_overhead: begin/end --> in that file.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from marked import replace_block


def timed(cmd: list[str], json_path: Path) -> dict:
    t0 = time.perf_counter()
    proc = subprocess.Popen([*cmd, "--json", str(json_path)], stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"failed: {' '.join(cmd)}")
    run_s = json.loads(json_path.read_text())["wall_time_s"]
    return {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime, "run_s": run_s}


def chunk_frames(mcap: Path) -> tuple[bytes, int, int]:
    """The zstd frames of every chunk, concatenated (one zstd stream), their uncompressed size
    and the number of message records."""
    data = mcap.read_bytes()
    pos, frames, raw, messages = 8, [], 0, 0
    while pos < len(data) - 8:
        opcode, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        body = pos + 9
        if opcode == 0x06:  # chunk
            raw += struct.unpack_from("<Q", data, body + 16)[0]
            clen = struct.unpack_from("<I", data, body + 28)[0]
            assert data[body + 32 : body + 32 + clen] == b"zstd"
            rlen = struct.unpack_from("<Q", data, body + 32 + clen)[0]
            frames.append(data[body + 40 + clen : body + 40 + clen + rlen])
        elif opcode == 0x07:  # message index: 16 bytes per message
            messages += struct.unpack_from("<I", data, body + 2)[0] // 16
        elif opcode == 0x0F:  # data end
            break
        pos = body + length
    return b"".join(frames), raw, messages


def zstd_bench(raw: Path, level: int) -> float:
    """Compression MB/s of the zstd CLI at `level` (negative: --fast)."""
    flag = [f"-b{level}"] if level > 0 else ["-b1", f"--fast={-level}"]
    out = subprocess.run(["zstd", *flag, "-B1MiB", "-i3", str(raw)], capture_output=True, text=True)
    # The CLI redraws its line with \r; the last "(xRATIO), C MB/s" is the final compression speed.
    speeds = re.findall(r"\(x[\d.]+\),\s*([\d.]+) MB/s", out.stdout + out.stderr)
    if not speeds:
        sys.exit(f"zstd -b: no speed in {out.stdout + out.stderr!r}")
    return float(speeds[-1])


def loadavg() -> str:
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--levels", type=int, nargs="*", default=[1, -1, -5])
    ap.add_argument("--update", type=Path)
    args = ap.parse_args()
    if shutil.which("zstd") is None:
        sys.exit("bag_overhead.py needs the zstd CLI for the floors (apt-get install zstd)")
    zstd_version = subprocess.run(["zstd", "--version"], capture_output=True, text=True).stdout
    zstd_version = re.search(r"v[\d.]+", zstd_version).group(0)
    base = [args.bin, "simulate", "--cycle", "wltc_class3b", "-q"]
    tmp = Path(tempfile.mkdtemp(prefix="bag_overhead."))
    configs = {"plain": [], "bag": ["--bag", "{dir}"], "bag_10hz": ["--bag", "{dir}", "--bag-rate-hz", "10"]}
    for level in args.levels:
        configs[f"bag_level_{level}"] = ["--bag", "{dir}", "--bag-zstd-level", str(level)]
    results: dict[str, list[dict]] = {k: [] for k in configs}
    sizes: dict[str, int] = {}
    load_start = loadavg()
    try:
        for _ in range(args.runs):
            for name, extra in configs.items():
                bag = tmp / name
                shutil.rmtree(bag, ignore_errors=True)
                results[name].append(timed(base + [a.replace("{dir}", str(bag)) for a in extra], tmp / "s.json"))
                if bag.exists():
                    sizes[name] = sum(p.stat().st_size for p in bag.iterdir())
        load_end = loadavg()
        frames, raw_bytes, messages = chunk_frames(tmp / "bag" / "bag_0.mcap")
        (tmp / "frames.zst").write_bytes(frames)
        subprocess.run(["zstd", "-d", "-q", "-f", str(tmp / "frames.zst"), "-o", str(tmp / "raw.bin")], check=True)
        raw = (tmp / "raw.bin").read_bytes()
        assert len(raw) == raw_bytes
        copies, target = [], memoryview(bytearray(len(raw)))
        for _ in range(6):  # the first touches the pages; a floor is the best of the warm ones
            t0 = time.perf_counter()
            target[:] = raw
            copies.append(time.perf_counter() - t0)
        del target
        zstd_mbps = {level: zstd_bench(tmp / "raw.bin", level) for level in dict.fromkeys([-3, *args.levels])}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    med = {k: {m: statistics.median(r[m] for r in v) for m in ("wall_s", "cpu_s", "run_s")} for k, v in results.items()}
    plain = med["plain"]
    lines = [
        f"`benches/bag_overhead.py --runs {args.runs}` (run by `benches/run.sh`): full WLTC class 3b, "
        f"dt = 10 ms (180 000 steps); medians of {args.runs} interleaved rounds; load average "
        f"{load_start} at the start, {load_end} at the end (2 cores). *run* is simulate's own "
        "`wall_time_s` (no process start-up; with a bag it includes finishing the file), CPU is "
        "user + sys of the process (both threads).",
        "",
        "| command | run [s] | wall [s] | CPU [s] | run / plain | bag size |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    labels = {
        "plain": "`simulate --cycle wltc_class3b -q`",
        "bag": "`… --bag DIR` (100 Hz, 10 topics, default level -3)",
        "bag_10hz": "`… --bag DIR --bag-rate-hz 10`",
    }
    for name, m in med.items():
        label = labels.get(name) or f"`… --bag DIR --bag-zstd-level {name.rsplit('_', 1)[1]}`"
        size = f"{sizes[name] / 1e6:.1f} MB" if name in sizes else "—"
        lines.append(
            f"| {label} | {m['run_s']:.3f} | {m['wall_s']:.3f} | {m['cpu_s']:.3f} | "
            f"{m['run_s'] / plain['run_s']:.0f}× | {size} |"
        )
    copy_s = min(copies[1:])
    lines += [
        "",
        f"Floors, on the {messages} messages of the default bag: {raw_bytes / 1e6:.0f} MB of MCAP records "
        f"before compression ({raw_bytes / messages:.0f} B a message with its 31-byte record header); "
        f"copying them once takes {copy_s * 1e3:.0f} ms (memcpy, {raw_bytes / copy_s / 1e9:.1f} GB/s); the zstd "
        f"CLI ({zstd_version}, one thread, 1 MiB blocks) compresses them at "
        + ", ".join(f"{mbps:.0f} MB/s at level {lv} ({raw_bytes / mbps / 1e6:.2f} s)" for lv, mbps in zstd_mbps.items())
        + ". The plain run takes "
        f"{plain['run_s'] * 1e3:.0f} ms, so 2× would leave {plain['run_s'] * 1e3:.0f} ms for the bag: "
        f"{raw_bytes / plain['run_s'] / 1e9:.0f} GB/s of compression.",
    ]
    text = "\n".join(lines)
    print(text)
    print(json.dumps({"medians": med, "sizes": sizes, "raw_bytes": raw_bytes, "messages": messages,
                      "memcpy_s": copy_s, "zstd_mbps": zstd_mbps}), file=sys.stderr)
    if args.update:
        replace_block(args.update, "bag_overhead", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
