#!/usr/bin/env bash
# Usage: launch_scripts/autoware.sh [ROS ARGS FOR BOTH NODES...]
#
# ev_plant in the place of Autoware's planning simulator (README "Autoware"): vehicle_plant in
# real time and autoware_interface in front of it, which takes /control/command/control_cmd (or,
# with -p input:=actuation, /control/command/actuation_cmd), gear_cmd, /vehicle/engage and
# /initialpose3d, and publishes /tf, /localization/kinematic_state, /localization/acceleration and
# /vehicle/status/* (velocity, steering, gear, control mode, actuation, battery charge). Start
# Autoware without its simulator (launch_simulator_engine:=false or the equivalent of your launch)
# in the same ROS_DOMAIN_ID. Ctrl-C stops both.
# Example: launch_scripts/autoware.sh --params-file params/safari.yaml -p initial_gear:=drive
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
if [[ ! -x "$BIN_DIR/autoware_interface" ]]; then
    echo "$(basename "$0"): $BIN_DIR/autoware_interface not found: run \`cargo build --release\`" >&2
    exit 2
fi
start vehicle_plant "$BIN_DIR/vehicle_plant" --ros-args "$@"
start autoware_interface "$BIN_DIR/autoware_interface" --ros-args "$@"
wait -n "${CHILDREN[@]}"
