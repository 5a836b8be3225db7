"""Turn benches/run.sh's raw results (one JSON object per record) into one table, printed, and
BENCHMARKS.md. Usage: report.py RAW.jsonl COMMANDS.txt OUT.md

Every figure is a median over the rounds of one run of the script; a ratio is the median of the
per-round ratios (ours and the peer measured back to back), not a ratio of numbers from
different runs.
"""

import json
import statistics
import sys
from collections import defaultdict
from pathlib import Path

DOC = Path(__file__).with_name("BENCHMARKS.head.md")


def load(raw: Path) -> dict:
    """The records, in order, grouped by kind. A record may span lines (a pretty-printed
    `simulate --json` summary inside it), so the file is read as a stream of JSON values."""
    kinds = defaultdict(list)
    text, pos, decoder = raw.read_text(), 0, json.JSONDecoder()
    while True:
        while pos < len(text) and text[pos].isspace():
            pos += 1
        if pos >= len(text):
            return kinds
        item, pos = decoder.raw_decode(text, pos)
        kinds[item["kind"]].append(item["data"])


def med(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def fmt(x, unit="", digits=3):
    if x is None:
        return "not measured"
    if isinstance(x, str):
        return x
    if abs(x) >= 1e6:
        s = f"{x / 1e6:.{digits}g} M"
    elif abs(x) >= 1e3:
        s = f"{x / 1e3:.{digits}g} k"
    else:
        s = f"{x:.{digits}g}"
    return f"{s}{unit}".replace(" M ", " M").strip()


def both(cpu, wall, unit=""):
    """A figure on the CPU clock, with the wall-clock one after it."""
    return f"{fmt(cpu, unit)} (wall {fmt(wall, unit)})"


def verdict(ok):
    return "—" if ok is None else ("met" if ok else "**not met**")


class Table:
    def __init__(self):
        self.rows = []

    def section(self, title):
        self.rows.append(("section", title))

    def row(self, what, ours, peer="", ratio="", target="", met=None):
        self.rows.append(("row", (what, ours, peer, ratio, target, verdict(met) if target else "")))

    def markdown(self):
        out = ["| measurement | ev_plant | peer | ratio | target | |", "| --- | --- | --- | --- | --- | --- |"]
        for kind, r in self.rows:
            if kind == "section":
                out.append(f"| **{r}** | | | | | |")
            else:
                out.append("| " + " | ".join(r) + " |")
        return "\n".join(out)

    def text(self):
        lines = [r if k == "section" else r for k, r in self.rows]
        cells = [r for k, r in self.rows if k == "row"]
        widths = [max(len(c[i]) for c in cells) for i in range(6)] if cells else [0] * 6
        header = ("measurement", "ev_plant", "peer", "ratio", "target", "")
        widths = [max(w, len(h)) for w, h in zip(widths, header)]
        out = ["  ".join(h.ljust(w) for h, w in zip(header, widths))]
        for k, r in self.rows:
            if k == "section":
                out.append(f"-- {r}")
            else:
                out.append("  ".join(c.replace("**", "").ljust(w) for c, w in zip(r, widths)))
        del lines
        return "\n".join(out)


def offline(k, t: Table, notes: list):
    """Offline figures. Each has two clocks: CPU time (what the kernel charged the process: it
    survives a loaded machine, waiting for a core is not charged) and wall time (ours: the
    `wall_time_s` of --json, the run without start-up; peers: perf_counter around the run)."""
    startup = med(s["cpu"]["cpu_s"] for s in k.get("startup", []))
    ours10, ours1 = k.get("ours_10ms", []), k.get("ours_1ms", [])
    fast, py10, py1 = k.get("fastsim", []), k.get("python_10ms", []), k.get("python_1ms", [])

    def cpu(o):  # our run's CPU without the process start-up
        return max(o["cpu"]["cpu_s"] - (startup or 0.0), 1e-6)

    def wall(o):
        return o["summary"]["wall_time_s"]

    t.section("offline: WLTC class 3b, one process — CPU time (wall time)")
    for label, runs in (("10 ms", ours10), ("1 ms", ours1)):
        if runs:
            steps, sim_s = runs[0]["summary"]["steps"], runs[0]["summary"]["sim_time_s"]
            t.row(f"`ev_plant simulate` dt = {label}: steps/s (driver + model + tally)",
                  both(steps / med(map(cpu, runs)), steps / med(map(wall, runs))))
            t.row(f"`ev_plant simulate` dt = {label}: real-time factor",
                  both(sim_s / med(map(cpu, runs)), sim_s / med(map(wall, runs)), "×"))
    if ours10 and fast:
        r_cpu = med(f["cpu_s_median"] / cpu(o) for o, f in zip(ours10, fast))
        r_wall = med(f["run_s_median"] / wall(o) for o, f in zip(ours10, fast))
        t.row(
            "whole WLTC 3b [ms]: ours at dt = 10 ms vs FASTSim at dt = 1 s",
            both(med(map(cpu, ours10)) * 1e3, med(map(wall, ours10)) * 1e3),
            both(med(f["cpu_s_median"] for f in fast) * 1e3, med(f["run_s_median"] for f in fast) * 1e3),
            both(r_cpu, r_wall, "× faster"),
            "≥ 10× faster",
            r_cpu >= 10 and r_wall >= 10,
        )
        t.row(
            "time per simulated second [µs]",
            both(med(cpu(o) / o["summary"]["sim_time_s"] for o in ours10) * 1e6,
                 med(wall(o) / o["summary"]["sim_time_s"] for o in ours10) * 1e6),
            both(med(f["cpu_s_median"] / f["sim_time_s"] for f in fast) * 1e6,
                 med(f["run_s_median"] / f["sim_time_s"] for f in fast) * 1e6),
        )
    py_rate = None
    if ours10 and py10:
        steps = ours10[0]["summary"]["steps"]
        r_cpu = med((p["cpu_time_s_median"] / p["steps"]) / (cpu(o) / steps) for o, p in zip(ours10, py10))
        r_wall = med((p["wall_time_s_median"] / p["steps"]) / (wall(o) / steps) for o, p in zip(ours10, py10))
        py_rate = med(p["steps"] / p["cpu_time_s_median"] for p in py10)
        t.row(
            "steps/s at dt = 10 ms vs the Python loop (benches/python_baseline.py)",
            both(steps / med(map(cpu, ours10)), steps / med(map(wall, ours10))),
            both(py_rate, med(p["steps"] / p["wall_time_s_median"] for p in py10)),
            both(r_cpu, r_wall, "×"),
            "≥ 100×",
            r_cpu >= 100 and r_wall >= 100,
        )
    crit = {c["id"]: c for c in k.get("criterion", [])}

    def rate(c):
        return c["benchmark"]["throughput"]["Elements"] / (c["estimates"]["median"]["point_estimate"] * 1e-9)

    # One row per benchmark, CPU clock | wall clock; the target is judged on the CPU clock (one
    # core's worth of work), or on the wall clock if only that was measured.
    for cid in sorted(c for c in crit if not c.startswith("cpu_")):
        on_cpu = crit.get(f"cpu_{cid}")
        shown = both(rate(on_cpu) if on_cpu else None, rate(crit[cid]))
        if cid == "step/model_1000_steps":
            judged = rate(on_cpu) if on_cpu else rate(crit[cid])
            t.row("criterion `step/model_1000_steps`: model steps/s", shown,
                  f"{fmt(py_rate)} (Python loop, driver + model)" if py_rate else "",
                  fmt(judged / py_rate, "×") if py_rate else "", "≥ 50 M steps/s", judged >= 50e6)
        else:
            t.row(f"criterion `{cid}`: steps/s", shown)

    t.section("offline: energy (Wh/km at the pack terminals, aux included)")
    base = ours10[0]["summary"]["wh_per_km"] if ours10 else None
    if ours10:
        t.row("ev_plant dt = 10 ms / 1 ms",
              f"{base:.2f}" + (f" / {ours1[0]['summary']['wh_per_km']:.2f}" if ours1 else ""))
    if ours10 and py10:
        devs = [py10[0]["wh_per_km"] / base - 1]
        line = f"{py10[0]['wh_per_km']:.2f}"
        if py1 and ours1:
            devs.append(py1[0]["wh_per_km"] / ours1[0]["summary"]["wh_per_km"] - 1)
            line += f" / {py1[0]['wh_per_km']:.2f}"
        dev = max(devs, key=abs)
        t.row("Python loop dt = 10 ms / 1 ms (same model)", "", line, f"{dev * 100:+.2g} %", "within 0.5 %", abs(dev) <= 0.005)
    if fast:
        f = fast[0]
        t.row("FASTSim 3.1.0, dt = 1 s (closest vehicle)", "", f"{f['wh_per_km']:.2f}",
              f"{f['wh_per_km'] / base - 1:+.1%} vs ours" if base else "")
        if ours10:
            s = ours10[0]["summary"]
            notes.append(
                f"FASTSim drove {f['distance_km']:.3f} km (ours {s['distance_km']:.3f} km at 10 ms); its worst "
                f"speed shortfall was {f['worst_speed_error_kmh']:.1f} km/h (ours {s['max_abs_speed_error_kmh']:.1f} km/h)."
            )
    for tag, what in (
        ("simpl_regen", "ev_plant, no regen power cap (`brakes.max_regen_power_w=1e9`)"),
        ("simpl_crr", "ev_plant, constant C_rr (`rolling_resistance_speed_ref_kmh=1e12`)"),
        ("simpl_air", "ev_plant, ρ = 1.2 kg/m³ (`air_density_kg_m3=1.2`)"),
        ("simpl_all", "ev_plant with all three of FASTSim's simplifications"),
    ):
        if k.get(tag) and base:
            w = k[tag][0]["summary"]["wh_per_km"]
            t.row(what, f"{w:.2f} ({w / base - 1:+.1%})", f"{fast[0]['wh_per_km']:.2f}" if fast else "",
                  f"{fast[0]['wh_per_km'] / w - 1:+.1%} FASTSim vs this" if fast else "")

    t.section("memory")
    for tag, what in (("ours_10ms", "dt = 10 ms"), ("ours_1ms", "dt = 1 ms")):
        if k.get(tag):
            t.row(f"peak RSS, `ev_plant simulate` {what}", fmt(med(o["cpu"]["maxrss_kib"] for o in k[tag]) / 1024, " MiB"))
    for r in k.get("rss", []):
        t.row(f"peak RSS, {r['what']}", fmt(r["kib"] / 1024, " MiB"), fmt(r.get("peer_kib", 0) / 1024, " MiB") if r.get("peer_kib") else "",
              target=r.get("target", ""), met=r.get("met"))


def lower_is_better(t: Table, what, ours, peer, unit, target, ok, digits=".0f"):
    """A row comparing a cost (time, CPU) of ours with the peer's: the ratio is how many times
    less ours costs."""
    t.row(what, f"{ours:{digits}}{unit}", f"{peer:{digits}}{unit}", fmt(peer / max(ours, 1e-3), "× less"), target, ok)


def online(k, t: Table, notes: list):
    """The ROS and fleet records written by benches/online.sh (see there for what each means)."""
    kinds = ("ros_idle", "ros_jitter", "ros_latency", "ros_lockstep", "fleet", "fleet_failed")
    if not any(x in k for x in kinds):
        t.section("online (ROS) and fleet")
        t.row("all ROS and fleet figures", "not measured in this run (BENCH_ONLINE=0)")
        return
    t.section("online: one plant node vs a plain rclpy plant (benches/rclpy_plant.py), DDS on loopback")
    for f in k.get("ros_failed", []):
        t.row(f"{f['what']}", f"**not measured**: {f['why'][:300]}")
        notes.append(f"Online, not measured ({f['what']}): {f['why']}")
    for r in k.get("ros_idle", []):
        o, p = r["ours"], r["peer"]
        if not o.get("hwm_kib"):
            t.row("CPU and RSS of one plant at 100 Hz", "**not measured**: vehicle_plant did not run (online-logs/plant100.err)")
            continue
        lower_is_better(t, "CPU of one plant at 100 Hz, no subscriber [% of a core]", o["cpu_pct"], p["cpu_pct"],
                        " %", "< 3 %", o["cpu_pct"] < 3, ".2f")
        t.row("RSS of one plant node at 100 Hz (peak)", fmt(o["hwm_kib"] / 1024, " MiB"), fmt(p["hwm_kib"] / 1024, " MiB"),
              fmt(p["hwm_kib"] / o["hwm_kib"], "× less"), "< 20 MB", o["hwm_kib"] * 1024 < 20e6)
    for r in k.get("ros_jitter", []):
        o, p = r["ours"], r["peer"]
        lower_is_better(t, "1 kHz step period: p99 of abs(period − 1 ms) (ours: `fleet --n 1`)", o["jitter_p99_us"],
                        p["jitter_p99_us"], " µs", "≤ 100 µs", o["jitter_p99_us"] <= 100)
        peer_hz = (p["ticks"] - 1) / p["measured_s"] if p.get("measured_s") else float("nan")
        peer_drift = f"{p['drift_us']:.0f} µs" if peer_hz > 990 else f"cannot keep 1 kHz: {peer_hz:.0f} Hz achieved"
        t.row(f"1 kHz: drift over {o['measured_s']:.0f} s (mean lateness, last second − first)",
              f"{o['drift_us']:.0f} µs", peer_drift, "", "no drift", abs(o["drift_us"]) < 1000)
        t.row("1 kHz: steps done of due; wake-ups > 1 period late (caught up)",
              f"{o['ticks_done']} of {o['ticks_due']}; {o['late_ticks']}", f"{p['ticks']} timer calls in {p['measured_s']:.0f} s")
    for r in k.get("ros_latency", []):
        o, p = r["ours"], r["peer"]
        if not o.get("samples"):
            t.row("command → state latency", "**not measured**: vehicle_plant did not answer (online-logs/lat-ours.err)")
            continue
        lower_is_better(t, "command → state latency p50, plant at 1 kHz (rclpy client)", o["p50_us"], p["p50_us"],
                        " µs", "≤ 1 ms", o["p50_us"] <= 1000)
        lower_is_better(t, "command → state latency p99", o["p99_us"], p["p99_us"], " µs", "≤ 3 ms", o["p99_us"] <= 3000)
        if o.get("lost") or p.get("lost"):
            notes.append(f"Latency: commands never reflected within 0.5 s: ours {o['lost']}, rclpy {p['lost']}.")
    for r in k.get("ros_lockstep", []):
        o, p = r["ours"], r["peer"]
        if not o:
            t.row("lockstep closed loop", "**not measured**: vehicle_plant did not run (online-logs/lock-plant.err)")
            continue
        ours = o["steps"] / o["wall_time_s"] if o else None
        peer = p["steps"] / p["wall_time_s"] if p else None
        t.row("lockstep closed loop, plant + driver processes: steps/s", fmt(ours), fmt(peer),
              fmt(ours / peer, "×") if ours and peer else "", "≥ 3000", ours is not None and ours >= 3000)
        if o and p:
            notes.append(f"Lockstep Wh/km over 120 s of WLTC 3b: ours {o['wh_per_km']:.6f}, rclpy loop {p['wh_per_km']:.6f}.")
    fleet = k.get("fleet", [])
    if fleet or k.get("fleet_failed"):
        t.section("fleet: N plants in one process (`fleet`), 100 Hz, no subscriber")
    for f in fleet:
        t.row(
            f"N = {f['n']}, {f['topics_per_car']} topic(s) each"
            + (f", {f['nodes']} node(s), {f['threads']} thread(s)" if f.get("nodes", f["n"]) != f["n"] else "")
            + ": CPU per plant · p99 abs(period − 10 ms) · msgs/s · RSS",
            f"{f['cpu_per_plant_pct']:.3g} % · {f['jitter_p99_us']:.0f} µs · {fmt(f['msgs_per_s'])} · {f['rss_mib']:.0f} MiB",
            f"tick work p99 {f['tick_work_p99_us'] / 1000:.2g} ms; setup {f['setup_s']:.1f} s"
            + (f"; {f['fds_per_car']:.1f} fds per car" if "fds_per_car" in f else ""),
            "kept up" if f["kept_up"] else f"behind: max {f['max_backlog_ticks']} ticks, {f['late_ticks']} late",
            "1000 plants keep up" if f["n"] == 1000 else "",
            f["kept_up"] if f["n"] == 1000 else None,
        )
        if f["n"] == 1000 and f["topics_per_car"] < 9:
            notes.append(f"Fleet: 1000 plants ran with {f['topics_per_car']} topic(s) each; with all nine and a "
                         "node per car they need more file descriptors than this machine's limit.")
    for f in k.get("fleet_failed", []):
        t.row(f"N = {f['n']}, topics {f['topics']}", "**failed**: " + f["why"].strip().replace("\n", " ")[:200],
              target="1000 plants keep up" if f["n"] == 1000 else "", met=False if f["n"] == 1000 else None)


def main() -> int:
    raw, commands, out = (Path(a) for a in sys.argv[1:4])
    k = load(raw)
    machine = k["machine"][0]
    t = Table()
    notes: list = []
    offline(k, t, notes)
    online(k, t, notes)
    loads = "; ".join(f"{x['when']}: {x['loadavg']}" for x in k.get("load", []))
    print(t.text())
    print(f"\nload average (1, 5, 15 min) — {loads}")
    head = DOC.read_text() if DOC.exists() else "# Benchmarks\n"
    md = [
        head.rstrip(),
        "",
        "## Latest run",
        "",
        f"- machine: {machine['cpu']}, {machine['cores']} cores, {machine['memory_gib']} GiB; {machine['rustc']}, Python {machine['python']}",
        f"- date: {machine['date']}; commit {machine['commit']}; {machine['runs']} rounds per offline figure",
        f"- load average (1, 5, 15 min): {loads}",
        "",
        t.markdown(),
        "",
        *[f"- {n}" for n in notes if n],
        "",
        "Commands (what `benches/run.sh` ran):",
        "",
        "```sh",
        commands.read_text().rstrip(),
        "```",
        "",
    ]
    # Figures measured by other scripts (sweeps, bags) keep their own sections, appended as-is.
    for section in sorted(DOC.with_name("sections").glob("*.md")):
        md += [section.read_text().rstrip(), ""]
    out.write_text("\n".join(md))
    print(f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
