#!/usr/bin/env bash
# The paper's equations as printed, one at a time: Wh/km of the default vehicle on a cycle
# (WLTC class 3a unless given) with each correction this model makes to the paper turned off
# (README "The paper and this model, side by side").
#
#   scripts/paper_ablation.sh [CYCLE]
#
# Eq. 3 without ρ is `--set vehicle.air_density_kg_m3=1` (the same force as ½·C_d·A_f·v²); each
# other correction is a patch in scripts/paper_ablation/ applied to a copy of crates/ev_model.
# Every variant runs `sim::run` with the embedded params/safari.yaml at dt = 10 ms, through a
# small runner built against the copy (the repository itself is not touched). Needs cargo; the
# build goes to $CARGO_TARGET_DIR/paper_ablation (or target/paper_ablation).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cycle=${1:-wltc_class3a}
target=${CARGO_TARGET_DIR:-$repo/target}/paper_ablation
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# variant name, patch file (or -), --set overrides
variants=(
  "as_committed - "
  "eq3_without_rho - vehicle.air_density_kg_m3=1"
  "eq9_sign eq9_sign.patch "
  "eq13_eta_t eq13_eta_t.patch "
  "regen_torque_rpm regen_torque_rpm.patch "
  "charge_branch charge_branch.patch "
)

printf '%-18s %s\n' variant "result on $cycle"
for line in "${variants[@]}"; do
  read -r name patch sets <<<"$line"
  dir=$work/$name
  mkdir -p "$dir/crates" "$dir/runner/src"
  cp -r "$repo/crates/ev_model" "$dir/crates/"
  cp -r "$repo/params" "$repo/cycles" "$dir/"
  if [[ $patch != - ]]; then
    patch -s -d "$dir" -p1 <"$repo/scripts/paper_ablation/$patch"
  fi
  cp "$repo/Cargo.lock" "$dir/runner/"
  cat >"$dir/runner/Cargo.toml" <<TOML
[package]
name = "paper_ablation_runner"
version = "0.0.0"
edition = "2021"
publish = false

[dependencies]
ev_model = { path = "../crates/ev_model" }

[workspace]
TOML
  cat >"$dir/runner/src/main.rs" <<'RUST'
use ev_model::{config, cycle::Cycle, sim};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (cycle, sets) = args.split_first().expect("usage: runner CYCLE [KEY=VALUE...]");
    let params = config::load(None, "vehicle_plant", sets).unwrap_or_else(|e| panic!("{e}"));
    let cycle = Cycle::load(cycle).unwrap_or_else(|e| panic!("{e}"));
    let s = sim::run(&params, &cycle, &sim::RunOptions::default(), |_| {}).expect("runs");
    println!(
        "{:.2} Wh/km, {:.3} km, {:.1} Wh, SOC end {:.6}, min {:.3} V, regen {:.1} Wh, friction {:.1} Wh, off the cycle {:.1} s",
        s.wh_per_km, s.distance_km, s.energy_wh, s.soc_end, s.min_pack_voltage_v, s.regen_wh,
        s.friction_brake_wh, s.off_cycle.time_s
    );
}
RUST
  cargo build --quiet --release --manifest-path "$dir/runner/Cargo.toml" --target-dir "$target"
  # shellcheck disable=SC2086 # the overrides are words
  printf '%-18s %s\n' "$name" "$("$target/release/paper_ablation_runner" "$cycle" $sets)"
done
