"""Short versions of the soaks of scripts/soak.sh (the same code, tests/python/soaklib.py): a few
laps of a short cycle in lockstep against `ev_plant simulate --laps`, and 10 s at 1 kHz on the
wall clock. The figures of the long runs are in RELIABILITY.md."""

from __future__ import annotations

import pytest

from rosgraph import node_binaries, probe, write_cycle_segment  # noqa: F401  (probe is a fixture)
from soaklib import lockstep_soak, realtime_soak

pytestmark = pytest.mark.dds

# RSS allowance after 10 s of the short real-time run [KiB]. At qos_depth 10 plant and driver
# settle (RustDDS discovery and per-reader state, send buffers filling, allocator arenas) within
# 8 s on an idle machine but only by about 30 s on a loaded one (the 10-minute soak: 18 764 KiB
# at 30 s, then +340 KiB over 540 s), so a 20 s run still sees the end of the warm-up: 816 KiB
# measured once here. 4 MiB covers that; a leak of 40 bytes per message published (≈ 10 topics
# × 10 000 steps after the warm-up) would not fit. scripts/soak.sh judges 1 MiB after 60 s.
SHORT_RSS_ALLOWANCE_KIB = 4096


@pytest.fixture(scope="module")
def bins():
    return node_binaries()


@pytest.mark.timeout(240)
def test_lockstep_soak_over_repeated_laps_equals_simulate_laps(bins, spawn, probe, tmp_path):
    """5 laps of a 60 s piece of WLTC 3b (30 000 steps) in lockstep, plant and driver both
    looping: bit-identical to `ev_plant simulate --laps 5`, final state over DDS included.
    Not judged here: the rclpy monitor's own losses (it is slower than the graph and drops at
    its KEEP_LAST history) and RSS (at the lockstep's qos_depth 1000 the send buffers are still
    filling in a 15 s run); scripts/soak.sh reports both over an hour."""
    cycle = write_cycle_segment(tmp_path / "wltc_0_60.csv", 0, 60)
    r = lockstep_soak(bins, spawn, probe, tmp_path, str(cycle), 5, rss_interval_s=0.5, warmup_s=4.0,
                      timeout_s=200)
    print(f"lockstep soak: {r.plant['steps']} steps in {r.wall_s:.1f} s; states {r.states}; rss {r.rss}")
    assert r.plant["steps"] == 30_000
    assert r.offline["laps"] == 5
    assert not r.mismatches, r.mismatches
    assert r.final_state_matches
    assert r.states["last"] == 30_000, "the monitor heard the last step"
    assert r.states["backwards"] == 0, r.states


@pytest.mark.timeout(120)
def test_realtime_soak_at_1khz_keeps_time_and_loses_nothing(bins, spawn, probe, tmp_path):
    """20 s at 1 kHz (RSS judged after 10 s, see SHORT_RSS_ALLOWANCE_KIB), driver_model closing the
    loop. Drift (the plant's steps × dt against its
    monotonic wall time, and the floor of receipt − stamp at the monitor, first against last 2 s)
    bound: 10 steps (10 ms). A loop timed as "last step + dt" would lose its wake-up latency every
    step (≥ 50 µs here: ≥ 500 ms over 10 s), while a shared 2-core machine can hold a wake-up or
    a delivery back by milliseconds — the bound separates the two without flaking;
    scripts/soak.sh judges one step over 10 minutes.
    Loss: every step number missing at the RELIABLE monitor must be one the plant never
    published (a late wake-up takes the due steps and publishes the last)."""
    r = realtime_soak(bins, spawn, probe, tmp_path, "wltc_class3b", 20.0, rate_hz=1000.0,
                      rss_interval_s=0.5, warmup_s=10.0, window_s=2.0)
    t, p = r.timing, r.plant
    print(f"real-time soak: timing {t}; plant {p}; states {r.states}; commands {r.commands}; "
          f"driver {r.driver}; rss {r.rss}")
    assert r.states["received"] > 10_000, r.states
    assert abs(t["plant_drift_ms"]) <= 10.0, t
    assert abs(t["drift_ms"]) <= 10.0, t
    assert r.states["missing"] <= p["steps_caught_up"], (r.states, p)
    # Commands are counted, not judged: driver_model reads states keep-last 10, so a starved
    # driver skips states (the 10-minute soak measured 2.2 % unanswered on this machine).
    assert r.states["backwards"] == 0 and r.commands["backwards"] == 0
    assert r.commands["received"] > 10_000, r.commands
    # driver_model's stopping line carries its counts (the 10-minute soak judges them).
    assert r.driver["commands_sent"] > 10_000 and r.driver["states_received"] > 10_000, r.driver
    for name, rss in r.rss.items():
        if rss["samples"] >= 4:
            assert rss["growth_after_warmup_kib"] <= SHORT_RSS_ALLOWANCE_KIB, (name, rss)
