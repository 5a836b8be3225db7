#!/usr/bin/env bash
# The long soaks of RELIABILITY.md (not part of scripts/test.sh; test_soak.py keeps a short version of
# each in the default suite). Inside a loopback-only network namespace (scripts/in_netns.sh):
#
#   lockstep   vehicle_plant (lockstep:=true) + driver_model on a looping cycle for LAPS laps
#              (default 4 × WLTC class 3b = 2 h simulated, 720 000 steps at 100 Hz); the plant's
#              summary and its final state over DDS must equal `ev_plant simulate --laps LAPS`
#              bit for bit; vehicle/state counted by `step` (no gaps); RSS sampled.
#   realtime   vehicle_plant on the wall clock at 1 kHz, closed by driver_model (1 kHz) on a
#              looping cycle, both at qos_depth 1000, for 600 s: drift (the floor of the
#              monitor's receipt − stamp, first against last 10 s) ≤ one step; RSS of plant
#              and driver sampled every 2 s (growth after a 60 s warm-up ≤ the allowance);
#              vehicle/state (by `step`) counted by a RELIABLE rclpy monitor and every command
#              driver_model sent read by the plant: nothing lost.
#
# Usage: scripts/soak.sh [--only lockstep|realtime] [--lockstep-laps N] [--realtime-s S]
#                        [--rate-hz HZ] [--warmup-s S] [--rss-allowance-kib K] [--out FILE]
# Writes the summary to target/soak/summary.txt (and .json) unless --out says otherwise.
# Exit status 0 when every check passed.
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$REPO"
export EV_PLANT_VENV="${EV_PLANT_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/ev_plant/venv}"
out=(--out "$REPO/target/soak/summary.txt")
for a in "$@"; do [[ "$a" == "--out" ]] && out=(); done
cargo build --release --bins
"$REPO/scripts/setup_python.sh"
exec "$REPO/scripts/in_netns.sh" "$EV_PLANT_VENV/bin/python" "$REPO/scripts/soak.py" "${out[@]}" "$@"
