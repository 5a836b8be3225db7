#!/usr/bin/env bash
# Usage: benches/run.sh [--quick]
#
# The benchmarks of BENCHMARKS.md in one go: builds what it needs, measures ev_plant against its peers
# in the same run, prints one table and writes BENCHMARKS.md at the repository root.
#   offline  `ev_plant simulate` on WLTC 3b at dt = 10 ms and 1 ms (wall_time_s of --json, i.e.
#            the run without process start-up) vs FASTSim 3.1.0 at its 1 s step and vs a plain
#            Python loop of the same model; criterion's step and whole-cycle figures; peak RSS.
#   bags     what `simulate --bag` costs (benches/bag_overhead.py; its table goes into
#            benches/sections/bags.md, which report.py appends)
#   python   the Python package (crates/ev_py, built into the bench venv) against the CLI and a
#            1000-point sweep against FASTSim's Python API (benches/python_api.py; its table goes
#            into benches/sections/python_package.md)
#   thermal  the cabin, HVAC and pack conditioning against FASTSim 3.1's thermal Bolt, UDDS from a
#            cold start at five ambients (benches/fastsim_thermal.py -> benches/sections/fastsim_thermal.md)
#   online   the ROS figures (jitter, latency, lockstep, CPU) vs a plain rclpy plant, and the
#            fleet of N plants in one process — inside scripts/in_netns.sh (loopback only).
# Rounds are interleaved (ours, then each peer, N times) so that load from other processes on
# this shared machine hits both sides alike; medians and per-round ratios are reported, and the
# load average is recorded before and after.
#
# Not a test, and not part of scripts/test.sh. Default total ≈ 15 minutes on 2 cores.
# Env:  BENCH_RUNS            rounds per offline measurement (default 5; --quick: 3)
#       BENCH_PY_RUNS_1MS     rounds of the Python baseline at 1 ms (default 1; 1.8 M Python steps)
#       BENCH_VENV            venv with fastsim + numpy (default ~/.cache/ev_plant/bench-venv)
#       BENCH_ONLINE=0        skip the ROS and fleet parts
#       BENCH_FLEET_SIZES     default "1 10 100 1000"
#       BENCH_CRITERION=0     skip criterion
#       CARGO_TARGET_DIR      as for cargo (default: target/)
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$REPO"
QUICK=0
[[ "${1:-}" == "--quick" ]] && QUICK=1
RUNS="${BENCH_RUNS:-$((QUICK ? 3 : 5))}"
PY_RUNS_1MS="${BENCH_PY_RUNS_1MS:-1}"
VENV="${BENCH_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/ev_plant/bench-venv}"
TARGET="${CARGO_TARGET_DIR:-$REPO/target}"
BIN="$TARGET/release"
OUT="$TARGET/bench"
RAW="$OUT/raw.jsonl"
mkdir -p "$OUT"
: > "$RAW"

stage() { printf '[bench] %s\n' "$*" >&2; }
# record KIND JSON: one line of raw results, tagged with what it is.
record() { printf '{"kind": "%s", "data": %s}\n' "$1" "$2" >> "$RAW"; }
load() { cut -d' ' -f1-3 /proc/loadavg; }
# The commands as run, for BENCHMARKS.md (paths relative to the repository).
cmd() { printf '%s\n' "$*" | sed "s#$REPO/##g; s#$HOME#~#g" >> "$OUT/commands.txt"; }
: > "$OUT/commands.txt"

stage "venv $VENV (pinned in benches/requirements-bench.txt)"
req_hash=$(sha256sum benches/requirements-bench.txt | cut -d' ' -f1)
if [[ "$(cat "$VENV/.requirements-hash" 2>/dev/null)" != "$req_hash" ]]; then
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install -q -r benches/requirements-bench.txt
    echo "$req_hash" > "$VENV/.requirements-hash"
fi
PY="$VENV/bin/python"

stage "cargo build --release --bins"
cargo build --release --bins -q
COMMIT="$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- src benches Cargo.toml || echo '+dirty')"
record machine "$(
    "$PY" - "$COMMIT" "$RUNS" <<'EOF'
import json, os, subprocess, sys, datetime
lscpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
model = next((l.split(":", 1)[1].strip() for l in lscpu.splitlines() if l.startswith("Model name")), "?")
mem_kb = next(int(l.split()[1]) for l in open("/proc/meminfo") if l.startswith("MemTotal"))
print(json.dumps({
    "cpu": model, "cores": os.cpu_count(), "memory_gib": round(mem_kb / 2**20, 1),
    "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
    "commit": sys.argv[1], "runs": int(sys.argv[2]),
    "rustc": subprocess.run(["rustc", "--version"], capture_output=True, text=True).stdout.strip(),
    "python": sys.version.split()[0],
}))
EOF
)"
record load "{\"when\": \"start\", \"loadavg\": \"$(load)\"}"

# --- offline -------------------------------------------------------------------------------------
simulate() { # simulate TAG DT [ARG ...]: one run; its --json summary and the kernel's CPU count
    local tag=$1 dt=$2
    shift 2
    local usage
    usage=$("$PY" benches/cpu_time.py "$BIN/ev_plant" simulate --dt "$dt" --json "$OUT/sim.json" -q "$@")
    record "$tag" "{\"summary\": $(cat "$OUT/sim.json"), \"cpu\": $usage}"
}
# Start-up alone (parameters, CLI, a 10-step cycle), subtracted from the CPU counts above.
printf 'time_s,speed_mps\n0,0\n1,0\n' > "$OUT/tiny_cycle.csv"
cmd "$PY benches/cpu_time.py $BIN/ev_plant simulate --dt 0.01 --json OUT.json -q   # and --dt 0.001; wall_time_s of OUT.json is the timed run"
cmd "$PY benches/cpu_time.py $BIN/ev_plant simulate --dt 0.1 --cycle tiny_cycle.csv -q   # start-up CPU, subtracted"
cmd "$PY benches/fastsim_wltc.py --runs 1"
cmd "$PY benches/python_baseline.py --runs 1 --dt 0.01        # and --dt 0.001"

stage "offline: $RUNS interleaved rounds of ev_plant (10 ms, 1 ms), FASTSim (1 s), Python loop (10 ms)"
for ((i = 1; i <= RUNS; i++)); do
    simulate startup 0.1 --cycle "$OUT/tiny_cycle.csv"
    simulate ours_10ms 0.01
    simulate ours_1ms 0.001
    record fastsim "$("$PY" benches/fastsim_wltc.py --runs 1)"
    record python_10ms "$("$PY" benches/python_baseline.py --runs 1 --dt 0.01)"
    stage "  round $i/$RUNS done (load $(load))"
done
stage "offline: Python loop at 1 ms ($PY_RUNS_1MS run(s))"
record python_1ms "$("$PY" benches/python_baseline.py --runs "$PY_RUNS_1MS" --dt 0.001)"

stage "offline: our model with FASTSim's simplifications, one at a time and together"
# What each FASTSim 3.1.0 simplification does to our Wh/km (results do not depend on timing).
NO_REGEN_CAP=(--set brakes.max_regen_power_w=1e9)
CONST_CRR=(--set vehicle.rolling_resistance_speed_ref_kmh=1e12)
AIR_1_2=(--set vehicle.air_density_kg_m3=1.2)
simulate simpl_regen 0.01 "${NO_REGEN_CAP[@]}"
simulate simpl_crr 0.01 "${CONST_CRR[@]}"
simulate simpl_air 0.01 "${AIR_1_2[@]}"
simulate simpl_all 0.01 "${NO_REGEN_CAP[@]}" "${CONST_CRR[@]}" "${AIR_1_2[@]}"
cmd "$BIN/ev_plant simulate ${NO_REGEN_CAP[*]} ${CONST_CRR[*]} ${AIR_1_2[*]} --json OUT.json -q   # and each --set alone"


if [[ "${BENCH_CRITERION:-1}" != 0 ]]; then
    stage "criterion (benches/step.rs): model steps and whole WLTC 3b"
    CRIT_ARGS=(--warm-up-time 1 --measurement-time "$((QUICK ? 2 : 4))")
    cargo bench -q --bench step -- "${CRIT_ARGS[@]}" > "$OUT/criterion.txt" 2>&1 \
        || { cat "$OUT/criterion.txt" >&2; exit 1; }
    cmd "cargo bench --bench step -- ${CRIT_ARGS[*]}"
    for est in "$TARGET"/criterion/*/*/new/estimates.json; do
        id=${est#"$TARGET/criterion/"}
        id=${id%/new/estimates.json}
        record criterion "{\"id\": \"$id\", \"estimates\": $(cat "$est"), \"benchmark\": $(cat "${est%estimates.json}benchmark.json")}"
    done
fi
stage "offline: the cost of writing a bag (benches/bag_overhead.py -> benches/sections/bags.md)"
cmd "python3 benches/bag_overhead.py --bin $BIN/ev_plant --runs $RUNS --update benches/sections/bags.md"
python3 benches/bag_overhead.py --bin "$BIN/ev_plant" --runs "$RUNS" --update benches/sections/bags.md \
    > "$OUT/bag_overhead.md" 2> "$OUT/bag_overhead.json"

stage "python: the ev_plant package in the bench venv (crates/ev_py, maturin), then benches/python_api.py"
PATH="$VENV/bin:$PATH" "$PY" -m pip install -q --disable-pip-version-check --no-input --force-reinstall \
    --no-deps --no-build-isolation ./crates/ev_py > "$OUT/python_wheel.log" 2>&1 \
    || { cat "$OUT/python_wheel.log" >&2; exit 1; }
cmd "$PY benches/python_api.py --rounds $RUNS --fastsim --bin $BIN/ev_plant --update benches/sections/python_package.md"
"$PY" benches/python_api.py --rounds "$RUNS" --fastsim --bin "$BIN/ev_plant" \
    --update benches/sections/python_package.md > "$OUT/python_api.json"
record python_api "$(cat "$OUT/python_api.json")"
cmd "$PY benches/calibrate.py --rounds $RUNS --bin $BIN/ev_plant --update benches/sections/calibration.md"
"$PY" benches/calibrate.py --rounds "$RUNS" --bin "$BIN/ev_plant" \
    --update benches/sections/calibration.md > "$OUT/calibrate.json"
record calibrate "$(cat "$OUT/calibrate.json")"
cmd "$PY benches/fastsim_thermal.py --bin $BIN/ev_plant --update benches/sections/fastsim_thermal.md"
"$PY" benches/fastsim_thermal.py --bin "$BIN/ev_plant" \
    --update benches/sections/fastsim_thermal.md > "$OUT/fastsim_thermal.json"
record fastsim_thermal "$(cat "$OUT/fastsim_thermal.json")"
record load "{\"when\": \"after offline\", \"loadavg\": \"$(load)\"}"

# --- online --------------------------------------------------------------------------------------
if [[ "${BENCH_ONLINE:-1}" != 0 ]]; then
    stage "ROS venv (scripts/setup_python.sh: rclpy, ev_plant msgs; cached)"
    export EV_PLANT_VENV="${EV_PLANT_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/ev_plant/venv}"
    scripts/setup_python.sh > "$OUT/setup_python.log" 2>&1 || { cat "$OUT/setup_python.log" >&2; exit 1; }
    stage "online (ROS) and fleet, inside scripts/in_netns.sh"
    BENCH_OUT="$OUT" BENCH_BIN="$BIN" BENCH_RAW="$RAW" BENCH_QUICK="$QUICK" \
        scripts/in_netns.sh benches/online.sh
    record load "{\"when\": \"after online\", \"loadavg\": \"$(load)\"}"
fi

stage "report"
"$PY" benches/report.py "$RAW" "$OUT/commands.txt" BENCHMARKS.md
