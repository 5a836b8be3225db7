#!/usr/bin/env bash
# The long fuzz run (not part of scripts/test.sh, which replays the corpus and runs a short
# property-based fuzz): cargo fuzz on each target for SECONDS (default 300) each.
# Needs cargo-fuzz (`cargo install cargo-fuzz`); RUSTC_BOOTSTRAP lets the stable toolchain take
# the sanitizer flags cargo fuzz passes. New crashes land in fuzz/artifacts/<target>/.
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SECONDS_EACH="${1:-300}"
cd "$REPO"
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz
export RUSTC_BOOTSTRAP=1
for target in $(cargo fuzz list); do
    mkdir -p "fuzz/corpus/$target"
    echo "[fuzz] $target for $SECONDS_EACH s"
    # The model's loaders start from the repository's files; the targets above it from their
    # seeds (fuzz/seeds/TARGET: a bag's seed is tens of kB, hence its longer inputs).
    if [[ -d "fuzz/seeds/$target" ]]; then
        seeds=("fuzz/seeds/$target")
    else
        seeds=(tests/invalid/params tests/invalid/cycles params cycles)
    fi
    max_len=8192
    [[ "$target" == battery_bag ]] && max_len=65536
    cargo fuzz run "$target" "fuzz/corpus/$target" "${seeds[@]}" -- \
        -max_total_time="$SECONDS_EACH" -max_len="$max_len" -timeout=5 2>&1 | grep -E '^(#[0-9]+[[:space:]]+DONE|Done [0-9]+ runs|INFO: .*corpus|==|SUMMARY|artifact)' || true
    if compgen -G "fuzz/artifacts/$target/*" >/dev/null; then
        echo "[fuzz] $target: crashes in fuzz/artifacts/$target" >&2
        exit 1
    fi
done
echo "[fuzz] no crashes"
