#!/usr/bin/env bash
# Usage: scripts/test_python.sh [PYTEST_ARG...]
#
# Sets up the Python venv (scripts/setup_python.sh; cached after the first run), then runs pytest
# on tests/python inside scripts/in_netns.sh (a network namespace with only lo). Extra arguments go
# to pytest. Exit status: pytest's, except that "no tests collected" (pytest's 5) is a failure too.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${EV_PLANT_VENV:-$REPO/.venv}"
export EV_PLANT_VENV="$VENV"

"$REPO/scripts/setup_python.sh"

# The nodes' RustDDS log (src/ros/context.rs): which participant id each took and which remote
# participants it found, so a failed test's report (tests/python/conftest.py) shows whether a node
# that was not discovered had found its peers. A few lines per process.
export RUST_LOG="${RUST_LOG:-rustdds::dds::participant=info,rustdds::discovery::discovery_db=info}"

cd "$REPO"
LOG=$(mktemp "${TMPDIR:-/tmp}/ev_plant-pytest.XXXXXX")
trap 'rm -f "$LOG"' EXIT

T0=$EPOCHREALTIME
set +e
"$REPO/scripts/in_netns.sh" "$VENV/bin/python" -m pytest -p no:cacheprovider -rfEs "$REPO/tests/python" "$@" 2>&1 | tee "$LOG"
rc=${PIPESTATUS[0]}
set -e
t=$(awk -v a="$T0" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }')

# pytest's own closing line, e.g. "===== 7 passed in 0.80s =====".
summary=$(grep -E '^=+ .*(passed|failed|error|skipped|no tests ran|deselected).* =+$' "$LOG" | tail -n 1 || true)
echo "[test_python] pytest exit $rc in $t s: ${summary:-no pytest summary line}"
if [[ $rc -eq 5 ]]; then
    echo "[test_python] FAILED: pytest collected no tests" >&2
    exit 1
fi
exit "$rc"
