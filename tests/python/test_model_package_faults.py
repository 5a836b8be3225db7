"""The model package under threads, signals, long runs and other processes (RELIABILITY.md,
"Python package"): results from many threads equal one thread's bit for bit, the GIL is released
in long calls (a Python thread keeps counting), Ctrl-C stops a long simulate or sweep with
KeyboardInterrupt and leaves no thread behind, memory stays flat over 10⁶ steps and 10⁴ runs,
and parameters, cycles and results cross to Dask (and Ray, where installed) worker processes.

No DDS here. Every figure a test measures is printed (pytest -s shows it).
"""

from __future__ import annotations

import json
import os
import pickle
import statistics
import threading
import time

import numpy as np
import pytest

import ev_plant
from sigint import interrupt_in_call

THREADS = 4


def short_cycle(name: str = "short", top_kmh: float = 40.0) -> ev_plant.Cycle:
    """A 30 s launch, cruise and stop with a grade: a few thousand steps."""
    t = np.arange(0.0, 31.0)
    v = np.interp(t, [0, 3, 12, 20, 28, 30], [0, 0, top_kmh, top_kmh, 0, 0])
    grade = np.where((t >= 12) & (t < 20), 3.0, 0.0)
    return ev_plant.Cycle.from_arrays(t, speed_kmh=v, grade_pct=grade, name=name)


def deterministic(summary: dict) -> dict:
    """A summary without its one run-to-run key (the drive's wall time)."""
    return {k: v for k, v in summary.items() if k != "wall_time_s"}


def same_run(a: ev_plant.SimResult, b: ev_plant.SimResult) -> bool:
    return deterministic(a.summary) == deterministic(b.summary) and list(a.columns) == list(b.columns) and all(
        np.array_equal(a.columns[c], b.columns[c], equal_nan=True) for c in a.columns
    )


# --- threads -------------------------------------------------------------------------------------


def workload(k: int) -> dict:
    """One thread's mix: a simulate, a sweep, a stepped plant; different per `k`."""
    params = ev_plant.Params().set("vehicle.mass_kg", 1300 + 100 * (k % 4))
    cycle = short_cycle(top_kmh=30.0 + 10 * (k % 3))
    rng = np.random.default_rng(k)
    accelerator = rng.uniform(0.0, 0.8, 3000)
    plant = ev_plant.Plant(params)
    stepped = [plant.step(a, 0.0).speed_mps for a in accelerator[:500]]
    many = plant.step_many(accelerator[500:], np.zeros(2500), columns=["speed_mps", "soc"])
    return {
        "run": ev_plant.simulate(params, cycle),
        "sweep": ev_plant.sweep(params, {"vehicle.gear_ratio": [6.0, 7.5, 9.0]}, cycle=cycle, workers=2).to_json(),
        "stepped": np.array(stepped),
        "many": many,
        "state": pickle.dumps(plant.state),
    }


def equal_workloads(a: dict, b: dict) -> bool:
    return (
        same_run(a["run"], b["run"])
        and a["sweep"] == b["sweep"]
        and np.array_equal(a["stepped"], b["stepped"])
        and all(np.array_equal(a["many"][c], b["many"][c]) for c in a["many"])
        and a["state"] == b["state"]
    )


def test_simulate_sweep_and_plants_from_many_threads_at_once_equal_one_thread_bit_for_bit():
    kinds = 4
    alone = [workload(k) for k in range(kinds)]
    # Every thread runs every kind, in a different order, all released at once by a barrier:
    # THREADS × kinds calls in flight with the GIL released in each.
    barrier = threading.Barrier(THREADS)
    results: dict = {}
    errors: list = []

    def run(thread: int) -> None:
        try:
            barrier.wait(timeout=60)
            for j in range(kinds):
                k = (thread + j) % kinds
                results[(thread, k)] = workload(k)
        except Exception as e:  # noqa: BLE001 — the test reports whatever was raised
            errors.append(e)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(THREADS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert len(results) == THREADS * kinds
    for (thread, k), result in results.items():
        assert equal_workloads(result, alone[k]), (thread, k)
    # And the kinds differ from one another, so equality above says something.
    assert not same_run(alone[0]["run"], alone[1]["run"])


def count_during(call) -> tuple:
    """Run `call` in a thread while this one counts in pure Python; `(counts during the call,
    the call's seconds, this thread's free-running count rate)`. The count is read by the
    calling thread right before and right after the call: had the call held the GIL, this thread
    could have counted only in the switch intervals (5 ms) around it."""
    counter = [0]
    span: dict = {}

    def worker():
        span["before"] = counter[0]
        t0 = time.perf_counter()
        call()
        span["seconds"] = time.perf_counter() - t0
        span["after"] = counter[0]

    def count_while(thread: threading.Thread) -> float:
        t0 = time.perf_counter()
        thread.start()
        while thread.is_alive():
            counter[0] += 1
        thread.join()
        return time.perf_counter() - t0

    # The free rate: the same loop while the other thread only sleeps.
    idle_s = count_while(threading.Thread(target=time.sleep, args=(0.3,)))
    rate = counter[0] / idle_s
    count_while(threading.Thread(target=worker))
    return span["after"] - span["before"], span["seconds"], rate


@pytest.mark.parametrize("what", ["simulate", "sweep", "step_many", "sweep_chunk"])
def test_a_python_thread_keeps_counting_while_a_long_call_runs(what):
    plant = ev_plant.Plant()
    n = 6_000_000
    pedals = np.full(n, 0.2), np.zeros(n)
    job = ev_plant.SweepJob(ev_plant.Params()._native, ["vehicle.gear_ratio=6:9:0.5"], ev_plant.Cycle("wltc_class3b")._native, 0.01, False, None)
    calls = {
        "simulate": lambda: ev_plant.simulate(laps=60, columns=False),
        "sweep": lambda: ev_plant.sweep(grid={"vehicle.gear_ratio": "4:10:0.1"}, cycle="wltc_class3b", workers=1),
        "step_many": lambda: plant.step_many(*pedals, columns=["soc"]),
        "sweep_chunk": lambda: job.evaluate_json(list(range(job.points)) * 8),
    }
    counted, seconds, rate = count_during(calls[what])
    share = counted / (rate * seconds)
    print(f"{what}: {seconds:.2f} s call, a Python thread counted {counted} ({share:.0%} of its free rate)")
    # Held, the GIL would let this thread count for at most ~10 ms of the call: a share below 1 %.
    assert seconds > 0.5, "the call is too short to tell"
    assert share > 0.05, (counted, seconds, rate)


# --- Ctrl-C --------------------------------------------------------------------------------------

# The child: a long call; on KeyboardInterrupt it prints when it caught it (CLOCK_MONOTONIC is
# one clock for every process), its message, and the threads left in the process.
CTRL_C_CHILD = """
import os, sys, threading, time, ev_plant
call = {
    "simulate": lambda: ev_plant.simulate(laps=100000, columns=False),
    "sweep": lambda: ev_plant.sweep(grid={"vehicle.gear_ratio": "4:10:0.01"}, cycle="wltc_class3b", workers=2, until_empty=True),
}[sys.argv[1]]
tasks_before = len(os.listdir("/proc/self/task"))
print("started", flush=True)
try:
    call()
    print("finished", flush=True)
except KeyboardInterrupt as e:
    caught = time.monotonic()
    time.sleep(0.2)  # a worker left running would still be listed
    print(json.dumps({"caught": caught, "message": str(e), "threads": threading.active_count(),
                      "tasks_before": tasks_before, "tasks_after": len(os.listdir("/proc/self/task"))}), flush=True)
""".replace("import os,", "import json, os,")

CTRL_C_BOUND_S = 0.2
CTRL_C_TRIALS = 4


def interrupt_once(venv_python, what: str) -> dict:
    child, sent = interrupt_in_call([str(venv_python), "-c", CTRL_C_CHILD, what])
    out, err = child.stdout, child.stderr
    assert child.returncode == 0 and "finished" not in out, (out, err)
    report = json.loads(out.strip().splitlines()[-1])
    report["latency_s"] = report["caught"] - sent
    return report


@pytest.mark.parametrize("what,message", [
    ("simulate", "simulate stopped after "),
    ("sweep", "sweep interrupted after "),
])
def test_ctrl_c_stops_a_long_call_at_once_and_leaves_no_thread_running(venv_python, what, message):
    reports = [interrupt_once(venv_python, what) for _ in range(CTRL_C_TRIALS)]
    latencies_ms = [r["latency_s"] * 1e3 for r in reports]
    print(f"{what}: SIGINT to KeyboardInterrupt caught: median {statistics.median(latencies_ms):.1f} ms, "
          f"max {max(latencies_ms):.1f} ms over {len(reports)} trials")
    for r in reports:
        assert r["message"].startswith(message), r
        # The sweep's workers are joined before the exception: the process is as it was.
        assert r["threads"] == 1 and r["tasks_after"] == r["tasks_before"], r
    assert max(latencies_ms) < CTRL_C_BOUND_S * 1e3, latencies_ms


# --- memory --------------------------------------------------------------------------------------


def test_a_run_too_long_to_keep_its_columns_raises_memory_error_and_the_summary_still_runs():
    # 2000 laps of WLTC 3b are 3.6e8 steps: 75 GB of columns. Refused before the first step.
    columns = len(ev_plant.STEP_COLUMNS)
    with pytest.raises(MemoryError, match=f"360000000 steps of {columns} columns do not fit in memory; columns=False"):
        ev_plant.simulate(laps=2000)
    assert ev_plant.simulate(laps=2, columns=False).summary["steps"] == 360_000


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def test_a_million_plant_steps_keep_the_resident_set_flat():
    plant = ev_plant.Plant()
    for _ in range(100_000):  # warm-up: allocator pools, caches
        plant.step(0.3, 0.0).speed_mps
    before = rss_bytes()
    for k in range(1_000_000):
        out = plant.step(0.3 if k % 2000 < 1500 else 0.0, 0.0 if k % 2000 < 1500 else 0.4)
        out.soc
    growth = rss_bytes() - before
    print(f"10^6 Plant.step: RSS {before / 2**20:.1f} MiB, growth {growth / 2**10:.0f} KiB")
    assert plant.state.step == 1_100_000
    # A step's result is 26 doubles (> 200 B): a leaked one per call would be > 200 MB.
    assert growth < 4 * 2**20, growth


def test_ten_thousand_simulate_calls_keep_the_resident_set_flat():
    params, cycle = ev_plant.Params(), ev_plant.Cycle.from_arrays([0.0, 2.0, 5.0], [0.0, 3.0, 0.0])
    first = ev_plant.simulate(params, cycle)
    for _ in range(500):  # warm-up
        ev_plant.simulate(params, cycle)
    before = rss_bytes()
    for _ in range(10_000):
        result = ev_plant.simulate(params, cycle)
    growth = rss_bytes() - before
    print(f"10^4 simulate: RSS {before / 2**20:.1f} MiB, growth {growth / 2**10:.0f} KiB")
    assert same_run(result, first)
    # Each run returns ~13 kB of columns and a summary: a leaked run per call would be > 100 MB.
    assert growth < 8 * 2**20, growth


# --- other processes -----------------------------------------------------------------------------


def round_trip_values():
    """Parameters, cycles and results, each with what its unpickled copy must equal."""
    params = ev_plant.Params().set(vehicle__gear_ratio=7.5)
    cycle = short_cycle()
    run = ev_plant.simulate(params, cycle)
    swept = ev_plant.sweep(params, {"vehicle.mass_kg": [1300, 1500]}, cycle=cycle, workers=1)
    plant = ev_plant.Plant(params)
    step = [plant.step(0.5, 0.0) for _ in range(300)][-1]
    return params, cycle, run, swept, plant, step


def assert_round_trip(originals, copies) -> None:
    params, cycle, run, swept, plant, step = originals
    p, c, r, s, pl, st = copies
    assert p == params and p.overrides == params.overrides
    assert c.name == cycle.name and all(np.array_equal(getattr(c, a), getattr(cycle, a)) for a in ("time_s", "speed_mps", "grade_rad"))
    assert same_run(r, run)
    assert s.to_json() == swept.to_json() and s.table == swept.table
    assert pickle.dumps(pl.state) == pickle.dumps(plant.state) and pl.params == plant.params
    assert np.array_equal(list(st.to_dict().values()), list(step.to_dict().values()), equal_nan=True)


def test_params_cycles_and_results_unpickle_to_equal_values():
    originals = round_trip_values()
    for protocol in range(2, pickle.HIGHEST_PROTOCOL + 1):
        assert_round_trip(originals, pickle.loads(pickle.dumps(originals, protocol=protocol)))


def simulate_remote(params: ev_plant.Params, cycle: ev_plant.Cycle):
    """What a worker does: a run, a stepped plant, back as pickles."""
    plant = ev_plant.Plant(params)
    steps = [plant.step(0.5, 0.0) for _ in range(300)]
    return os.getpid(), ev_plant.simulate(params, cycle), plant, steps[-1]


def test_params_cycles_and_results_cross_a_dask_local_cluster_of_processes():
    distributed = pytest.importorskip("distributed")
    params, cycle, run, _, plant, step = round_trip_values()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=2, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        # Four runs on two worker processes with two threads each: runs in parallel threads of
        # another process, every one bit for bit the local run.
        futures = [client.submit(simulate_remote, params, cycle, pure=False) for _ in range(4)]
        answers = client.gather(futures)
    assert {pid for pid, *_ in answers} - {os.getpid()}, "ran in this process"
    for _, remote_run, remote_plant, remote_step in answers:
        assert same_run(remote_run, run)
        assert pickle.dumps(remote_plant.state) == pickle.dumps(plant.state)
        assert np.array_equal(list(remote_step.to_dict().values()), list(step.to_dict().values()), equal_nan=True)


def test_params_cycles_and_results_cross_ray_workers():
    ray = pytest.importorskip("ray", reason="Ray is not installed (scripts/requirements-py.txt leaves it out: a large wheel)")
    params, cycle, run, _, plant, _ = round_trip_values()
    # The workers import this module for `simulate_remote`, as a Dask worker does.
    here = os.path.dirname(os.path.abspath(__file__))
    ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False,
             configure_logging=False, runtime_env={"env_vars": {"PYTHONPATH": here}})
    try:
        remote = ray.remote(simulate_remote)
        answers = ray.get([remote.remote(params, cycle) for _ in range(2)], timeout=120)
        stored = ray.get(ray.put((params, cycle, run)))
    finally:
        ray.shutdown()
    assert same_run(stored[2], run) and stored[0] == params
    for pid, remote_run, remote_plant, _ in answers:
        assert pid != os.getpid()
        assert same_run(remote_run, run)
        assert pickle.dumps(remote_plant.state) == pickle.dumps(plant.state)
