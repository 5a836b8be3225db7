#!/usr/bin/env bash
# The online half of benches/run.sh; run by it inside scripts/in_netns.sh (it refuses otherwise),
# with BENCH_OUT, BENCH_BIN, BENCH_RAW and BENCH_QUICK set. Each figure is measured for ours and
# for the plain rclpy plant (benches/rclpy_plant.py) back to back:
#   - CPU and RSS of one plant at 100 Hz (/proc/PID/stat and status, after a warm-up);
#   - 1 kHz step-period jitter and drift over BENCH_JITTER_S (default 60 s): ours is `fleet --n 1`,
#     the same Ticker, model and nine publishers as vehicle_plant, which measures its own wake-ups
#     (vehicle_plant does not report them); rclpy_plant.py measures its timer the same way;
#   - command-to-state latency from an rclpy client (benches/latency_client.py), plant at 1 kHz;
#   - lockstep closed loop across two processes (plant + driver) on 120 s of WLTC 3b at 100 Hz;
#   - the fleet at N = BENCH_FLEET_SIZES plants in one process.
# Every process started here is ended by its PID.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$REPO"
: "${BENCH_OUT:?run through benches/run.sh}" "${BENCH_BIN:?}" "${BENCH_RAW:?}"
QUICK="${BENCH_QUICK:-0}"
[[ "$(awk -F: 'NR > 2 { gsub(/ /, "", $1); print $1 }' /proc/self/net/dev)" == "lo" ]] \
    || { echo "online.sh: not in a loopback-only namespace (use scripts/in_netns.sh)" >&2; exit 125; }
ROS_PY="${EV_PLANT_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/ev_plant/venv}/bin/python"
JITTER_S="${BENCH_JITTER_S:-$((QUICK ? 10 : 60))}"
CPU_S="${BENCH_CPU_S:-$((QUICK ? 5 : 10))}"
FLEET_S="${BENCH_FLEET_S:-$((QUICK ? 6 : 10))}"
# N, N:TOPICS (a --topics list) or N:TOPICS:one (`--nodes one --threads 2`: one node /fleet for
# every car, 2 fds per publisher instead of 20 per car, the cars stepped in 2 groups). 1000 plants
# with all nine topics and a node each need more file descriptors than this machine allows
# (limit 20 000); 1000:all:one fits.
SIZES="${BENCH_FLEET_SIZES:-1 10 100 300 1000 1000:vehicle/state 1000:all:one}"
LOG="$BENCH_OUT/online-logs"
rm -rf "$LOG" # nothing from an earlier run may be read as this run's result
mkdir -p "$LOG"

stage() { printf '[bench] online: %s\n' "$*" >&2; }
record() { printf '{"kind": "%s", "data": %s}\n' "$1" "$2" >> "$BENCH_RAW"; }
cmd() { printf '%s\n' "$*" | sed "s#$REPO/##g; s#$HOME#~#g" >> "$BENCH_OUT/commands.txt"; }
PIDS=()
cleanup() { for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
# start NAME CMD...: background process, its PID in $! and in PIDS for the trap.
start() {
    local name=$1
    shift
    "$@" > "$LOG/$name.out" 2> "$LOG/$name.err" &
    PIDS+=($!)
}
stop() { kill -TERM "$1" 2>/dev/null || true; wait "$1" 2>/dev/null || true; }
# running NAME PID WHAT: true while PID runs; otherwise records WHAT as not measured, with the
# last line the process wrote to stderr, and is false.
running() {
    sleep 1
    kill -0 "$2" 2>/dev/null && return 0
    local why
    why=$(tail -n 1 "$LOG/$1.err" | "$ROS_PY" -c 'import json,sys; print(json.dumps(sys.stdin.read().strip()))')
    record ros_failed "{\"what\": \"$3\", \"why\": $why}"
    return 1
}
cpu_ticks() { awk '{ sub(/^.*\) /, ""); print $12 + $13 }' "/proc/$1/stat"; }
vm() { awk -v k="$2:" '$1 == k { print $2 }' "/proc/$1/status"; }

# --- one plant at 100 Hz: CPU and memory ---------------------------------------------------------
measure_idle_plant() { # measure_idle_plant NAME CMD...: prints {"cpu_pct":, "rss_kib":, "hwm_kib":}
    local name=$1
    shift
    start "$name" "$@"
    local pid=$!
    running "$name" "$pid" "CPU and RSS at 100 Hz ($name)" || return 0
    sleep 2 # start-up and discovery
    local c0 t0 c1 t1
    c0=$(cpu_ticks "$pid")
    t0=$EPOCHREALTIME
    sleep "$CPU_S"
    c1=$(cpu_ticks "$pid")
    t1=$EPOCHREALTIME
    local rss hwm
    rss=$(vm "$pid" VmRSS)
    hwm=$(vm "$pid" VmHWM)
    stop "$pid"
    awk -v c="$((c1 - c0))" -v a="$t0" -v b="$t1" -v r="$rss" -v h="$hwm" \
        'BEGIN { printf "{\"cpu_pct\": %.3f, \"rss_kib\": %d, \"hwm_kib\": %d}\n", c / (b - a), r, h }'
}
stage "one plant at 100 Hz, ${CPU_S} s each: vehicle_plant, then rclpy_plant.py"
ours=$(measure_idle_plant plant100 "$BENCH_BIN/vehicle_plant")
peer=$(measure_idle_plant rclpy100 "$ROS_PY" benches/rclpy_plant.py --rate-hz 100)
[[ -n "$ours" && -n "$peer" ]] && record ros_idle "{\"ours\": $ours, \"peer\": $peer, \"seconds\": $CPU_S}"
cmd "$BENCH_BIN/vehicle_plant    # 100 Hz, command mode, no subscriber; CPU from /proc/PID/stat over ${CPU_S} s, RSS from /proc/PID/status"
cmd "$ROS_PY benches/rclpy_plant.py --rate-hz 100"

# --- 1 kHz jitter and drift ----------------------------------------------------------------------
stage "1 kHz for ${JITTER_S} s: fleet --n 1, then rclpy_plant.py"
"$BENCH_BIN/fleet" --n 1 --rate-hz 1000 --duration-s "$((JITTER_S + 2))" --warmup-s 2 \
    --summary "$LOG/jitter-ours.json" > /dev/null 2> "$LOG/jitter-ours.err"
start rclpy1k "$ROS_PY" benches/rclpy_plant.py --rate-hz 1000 --summary "$LOG/jitter-peer.json"
sleep "$((JITTER_S + 2))"
stop "$!"
record ros_jitter "{\"ours\": $(cat "$LOG/jitter-ours.json"), \"peer\": $(cat "$LOG/jitter-peer.json")}"
cmd "$BENCH_BIN/fleet --n 1 --rate-hz 1000 --duration-s $((JITTER_S + 2)) --warmup-s 2 --summary F"
cmd "$ROS_PY benches/rclpy_plant.py --rate-hz 1000 --summary F   # SIGTERM after $((JITTER_S + 2)) s"

# --- command-to-state latency --------------------------------------------------------------------
SAMPLES=$((QUICK ? 200 : 500))
stage "command-to-state latency, $SAMPLES commands, plants at 1 kHz"
latency() { # latency NAME CMD...: the client's JSON against that plant
    local name=$1
    shift
    start "$name" "$@"
    local pid=$!
    running "$name" "$pid" "latency ($name)" || return 0
    "$ROS_PY" benches/latency_client.py --samples "$SAMPLES" 2> "$LOG/$name-client.err"
    stop "$pid"
}
ours=$(latency lat-ours "$BENCH_BIN/vehicle_plant" --ros-args -p rate_hz:=1000.0)
peer=$(latency lat-peer "$ROS_PY" benches/rclpy_plant.py --rate-hz 1000)
[[ -n "$ours" && -n "$peer" ]] && record ros_latency "{\"ours\": $ours, \"peer\": $peer}"
cmd "$BENCH_BIN/vehicle_plant --ros-args -p rate_hz:=1000.0 & $ROS_PY benches/latency_client.py --samples $SAMPLES"
cmd "$ROS_PY benches/rclpy_plant.py --rate-hz 1000 & $ROS_PY benches/latency_client.py --samples $SAMPLES"

# --- lockstep closed loop across processes -------------------------------------------------------
SEGMENT="$BENCH_OUT/wltc3b_0_120.csv"
awk -F, 'NR == 1 || ($1 + 0 <= 120 && $1 !~ /^#/)' cycles/wltc_class3b.csv > "$SEGMENT"
stage "lockstep: plant + driver over DDS, 120 s of WLTC 3b at 100 Hz (12 000 steps)"
start lock-plant "$BENCH_BIN/vehicle_plant" --ros-args -p lockstep:=true -p "cycle:=$SEGMENT" \
    -p "summary_file:=$LOG/lockstep-ours.json"
plant_pid=$!
running lock-plant "$plant_pid" "lockstep (vehicle_plant)" || true
start lock-driver "$BENCH_BIN/driver_model" --ros-args -p "cycle:=$SEGMENT"
driver_pid=$!
wait "$plant_pid" || true
stop "$driver_pid"
start lock-rplant "$ROS_PY" benches/rclpy_plant.py --lockstep --cycle "$SEGMENT" --summary "$LOG/lockstep-peer.json"
plant_pid=$!
start lock-rdriver "$ROS_PY" benches/rclpy_plant.py --driver --cycle "$SEGMENT"
driver_pid=$!
timeout 300 tail --pid="$plant_pid" -f /dev/null || stop "$plant_pid"
stop "$driver_pid"
record ros_lockstep "{\"ours\": $(cat "$LOG/lockstep-ours.json" 2>/dev/null || echo null), \"peer\": $(cat "$LOG/lockstep-peer.json" 2>/dev/null || echo null)}"
cmd "$BENCH_BIN/vehicle_plant --ros-args -p lockstep:=true -p cycle:=SEGMENT -p summary_file:=F & $BENCH_BIN/driver_model --ros-args -p cycle:=SEGMENT"
cmd "$ROS_PY benches/rclpy_plant.py --lockstep --cycle SEGMENT --summary F & $ROS_PY benches/rclpy_plant.py --driver --cycle SEGMENT"

# --- the fleet -----------------------------------------------------------------------------------
for spec in $SIZES; do
    IFS=: read -r n topics nodes <<< "$spec"
    topics=${topics:-all}
    layout=()
    [[ "$nodes" == one ]] && layout=(--nodes one --threads 2)
    tag="$n-${topics//\//_}${nodes:+-$nodes}"
    stage "fleet: $n plant(s) at 100 Hz, topics $topics ${layout[*]}, ${FLEET_S} s after a 3 s warm-up"
    if timeout 600 "$BENCH_BIN/fleet" --n "$n" --topics "$topics" "${layout[@]}" --rate-hz 100 \
        --duration-s "$((FLEET_S + 3))" --warmup-s 3 --summary "$LOG/fleet-$tag.json" > /dev/null \
        2> "$LOG/fleet-$tag.err"; then
        record fleet "$(cat "$LOG/fleet-$tag.json")"
    else
        why=$(grep -v '^\[fleet\] [0-9]* plants' "$LOG/fleet-$tag.err" | tail -n 2 \
            | "$ROS_PY" -c 'import json,sys; print(json.dumps(sys.stdin.read()))')
        record fleet_failed "{\"n\": $n, \"topics\": \"$topics\", \"why\": $why}"
    fi
done
cmd "$BENCH_BIN/fleet --n N --topics T --rate-hz 100 --duration-s $((FLEET_S + 3)) --warmup-s 3 --summary F   # N[:T[:one]] = $SIZES; :one adds --nodes one --threads 2"
