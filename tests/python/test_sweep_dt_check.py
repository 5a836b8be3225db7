"""`ev_plant.sweep(dt_check=…)`: the same step check as `ev_plant sweep --dt-check` (README
"Sweeps"), its warning above `dt_tolerance`, and bad input refused."""

from __future__ import annotations

import json
import pickle
import warnings
from concurrent.futures import ProcessPoolExecutor

import pytest

import ev_plant
from rosgraph import bins  # noqa: F401
from test_model_package import cli, short_cycle_csv


def _sweep(cycle_csv, **kw):
    return ev_plant.sweep(grid={"vehicle.gear_ratio": (6, 9, 1)}, cycle=ev_plant.Cycle(cycle_csv),
                          dt=0.05, workers=2, **kw)


def test_the_check_equals_the_cli_json(bins, tmp_path):
    cycle_csv = short_cycle_csv(tmp_path / "short.csv")
    cli(bins, "sweep", "--cycle", str(cycle_csv), "--dt", "0.05", "--set", "vehicle.gear_ratio=6:9:1",
        "--dt-check", "0.01:2", "--json", str(tmp_path / "s.json"), "-q")
    theirs = json.loads((tmp_path / "s.json").read_text())
    for given in ("0.01:2", (0.01, 2)):
        ours = _sweep(cycle_csv, dt_check=given)
        assert ours.dt_check == theirs["dt_check"] and ours.to_json() == theirs
    assert ours.dt_check["points"] == [0, 3]
    # Through an executor the sample runs in this process: the same check.
    with ProcessPoolExecutor(max_workers=2) as pool:
        pooled = _sweep(cycle_csv, dt_check="0.01:2", executor=pool)
    assert pooled.dt_check == theirs["dt_check"]
    job = ev_plant._model.SweepJob(ev_plant.Params()._native, ["vehicle.gear_ratio=6:9:1"],
                                   ev_plant.Cycle(cycle_csv)._native, 0.05, False, None, "0.01:2", 0.5)
    assert pickle.loads(pickle.dumps(job)).points == 4


def test_the_tolerance_warns_only_when_the_difference_is_above_it(tmp_path):
    cycle_csv = short_cycle_csv(tmp_path / "short.csv")
    measured = max(m["max_rel"] for m in _sweep(cycle_csv, dt_check=0.01).dt_check["metrics"])
    with pytest.warns(UserWarning, match="is outside --dt-tolerance"):
        tight = _sweep(cycle_csv, dt_check=0.01, dt_tolerance=measured / 2)
    assert tight.dt_check["exceeded"] is True
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loose = _sweep(cycle_csv, dt_check=0.01, dt_tolerance=measured * 2)
    assert loose.dt_check["exceeded"] is False and loose.dt_check["warning"] is None


def test_bad_checks_are_refused(tmp_path):
    cycle_csv = short_cycle_csv(tmp_path / "short.csv")
    with pytest.raises(ValueError, match="fine step 0.05 s is not smaller than the sweep's --dt 0.05 s"):
        _sweep(cycle_csv, dt_check=0.05)
    with pytest.raises(ValueError, match="N = 0"):
        _sweep(cycle_csv, dt_check=(0.01, 0))
    with pytest.raises(ValueError, match="dt_tolerance needs dt_check"):
        _sweep(cycle_csv, dt_tolerance=0.01)
