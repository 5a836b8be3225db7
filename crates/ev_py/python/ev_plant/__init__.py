"""ev_plant: the converted electric vehicle's forward-approach model from Python.

The model is the Rust crate ``ev_model`` (``ev_plant._model``); results equal ``ev_plant
simulate`` / ``ev_plant sweep`` bit for bit. Units are in every name: ``_s``, ``_mps``,
``_nm``, ``_w``, ``_v``, ``_a``, ``_wh``, ``_pct``, ``_rad``.

- :class:`Params`: a vehicle's parameters (the embedded safari vehicle, a ROS 2 parameter file,
  a dict), with ``set`` overrides validated as ``--set`` is.
- :class:`Cycle`: a built-in cycle, a CSV file, or NumPy arrays; ``with_route`` for grade by
  distance.
- :func:`simulate`: the offline run; ``.summary`` (the ``simulate --json`` keys) and every step
  column as a NumPy array.
- :class:`Plant`: the plant stepped by the caller (co-simulation, controllers, MPC/RL rollback).
- :func:`perf`, :func:`sweep`: the standard performance tests and design sweeps.

The repository's ROS 2 messages are a package of their own, ``ev_plant_msgs``
(``from ev_plant_msgs.msg import VehicleState``); this folder holds only the model.
"""

from __future__ import annotations

import json
import os
import warnings
from concurrent.futures import Executor
from typing import Any, Iterable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _model
from ._model import CycleFileError, ParameterError, PlantState, Step, SweepJob, step_columns

__all__ = [
    "Params",
    "Cycle",
    "SimResult",
    "Plant",
    "PlantState",
    "Plants",
    "Step",
    "SweepResult",
    "ParameterError",
    "CycleFileError",
    "simulate",
    "perf",
    "sweep",
    "calibrate",
    "Calibration",
    "step_columns",
    "STEP_COLUMNS",
    "MAX_DT_S",
    "DEFAULT_CYCLE",
]

#: The per-step columns, in order (``simulate --csv``'s header); limits are 0.0 or 1.0.
STEP_COLUMNS: tuple = tuple(step_columns())
#: Largest step the runner accepts [s].
MAX_DT_S: float = _model.MAX_DT_S
#: The cycle ``ev_plant simulate`` drives by default.
DEFAULT_CYCLE = "wltc_class3b"


def _yaml_value(value: Any) -> str:
    """A Python value as the YAML text ``--set KEY=VALUE`` takes (JSON is YAML)."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, np.ndarray):
        value = value.tolist()
    return json.dumps(value)


class Params:
    """A vehicle's parameters, validated as ``ev_plant simulate --params FILE --set K=V`` is.

    ``Params()`` is the embedded default (params/safari.yaml, the paper's safari vehicle).
    Objects are immutable: :meth:`set` returns a new one. Refused values raise
    :class:`ParameterError` (a ``ValueError``) with ``.source``, ``.key`` and ``.reason``, the
    CLI's words.
    """

    __slots__ = ("_native",)

    def __init__(self, _native: Optional[_model.Params] = None, **overrides: Any) -> None:
        native = _native if _native is not None else _model.Params()
        if overrides:
            native = native.with_overrides(_assignments(overrides))
        self._native = native

    @classmethod
    def from_yaml(cls, path: Union[str, os.PathLike], *overlays: Union[str, os.PathLike]) -> "Params":
        """A ROS 2 parameter file (``/**: ros__parameters: {vehicle: …, motor: …}``), with
        partial files laid over it in order as ``simulate --params PATH --overlay FILE`` lays
        them. A partial file alone is an overlay of the default: ``Params().overlay(FILE)``."""
        params = cls(_model.Params.from_yaml(os.fspath(path)))
        return params.overlay(*overlays) if overlays else params

    def overlay(self, *paths: Union[str, os.PathLike]) -> "Params":
        """A copy with partial parameter files (an efficiency map, a heavier vehicle) laid over
        the parameter file in order, as ``simulate --overlay`` does; ``set`` overrides made
        before stay on top."""
        return Params(self._native.with_overlays([os.fspath(p) for p in paths]))

    @classmethod
    def from_dict(cls, parameters: Mapping[str, Any], source: str = "<dict>") -> "Params":
        """Nested groups as :meth:`to_dict` gives them (``{"vehicle": {"mass_kg": 1400, …}}``).

        Every parameter is required, as in a parameter file; for a few changes use :meth:`set`.
        """
        text = json.dumps({"/**": {"ros__parameters": _plain(parameters)}})
        return cls(_model.Params.from_text(text, source))

    def set(self, key: Optional[str] = None, value: Any = None, **overrides: Any) -> "Params":
        """A copy with overrides: ``set("vehicle.gear_ratio", 8)`` or keywords with ``__`` for
        the dots, ``set(vehicle__gear_ratio=8, vehicle__mass_kg=1500)``. Derived keys work too
        (``motor.torque_scale``, ``motor.peak_power_w``, ``battery.cells_parallel``, …)."""
        assignments = []
        if key is not None:
            assignments.append(f"{key}={_yaml_value(value)}")
        assignments.extend(_assignments(overrides))
        return Params(self._native.with_overrides(assignments))

    def to_dict(self) -> dict:
        """The validated parameters as nested groups (keys carry their units)."""
        return json.loads(self._native.to_json())

    def flat(self) -> dict:
        """Every parameter by dotted key (``"vehicle.mass_kg": 1400.0``), in file order."""
        return {k: json.loads(v) for k, v in self._native.flat()}

    def get(self, key: str) -> Any:
        """One parameter by dotted key; ``KeyError`` naming it if there is none."""
        flat = self.flat()
        if key not in flat:
            raise KeyError(f"no parameter `{key}`")
        return flat[key]

    def __getitem__(self, key: str) -> Any:
        return self.get(key)

    @property
    def source(self) -> str:
        """Where the values came from (file, embedded default, ``with --set``)."""
        return self._native.source

    @property
    def overrides(self) -> list:
        """The ``KEY=VALUE`` overrides applied, in order."""
        return list(self._native.overrides)

    @staticmethod
    def describe(key: str) -> dict:
        """A model key's row of the parameter catalog, the one ``ros2 param describe`` and the
        FMU show: ``unit`` (Modelica notation, or None), ``description``, ``choices`` of a text
        key, and the bounds validation refuses a value outside of: ``min``/``max`` (``-inf``/
        ``inf`` where unbounded), ``min_open``/``max_open``, and ``rule`` in words
        (``"in (0, 1000000]"``). A list key's row bounds each entry; ``key[3]`` describes its
        list. ``KeyError`` naming the key if the model has no such parameter."""
        rows = _catalog()
        row = rows.get(key.split("[")[0])
        if row is None:
            raise KeyError(f"no parameter `{key}`")
        return dict(row)

    @staticmethod
    def catalog() -> list:
        """:meth:`describe` of every model key, in parameter-file order."""
        return [dict(row) for row in _catalog().values()]

    def __repr__(self) -> str:
        return f"Params({self.source!r}, overrides={self.overrides!r})"

    def __eq__(self, other: object) -> bool:
        """Equal when every parameter value is: where the values came from does not count."""
        if not isinstance(other, Params):
            return NotImplemented
        return self.flat() == other.flat()

    __hash__ = None  # mutable-looking value semantics: equal objects need not hash alike

    def __reduce__(self):
        return (Params, (self._native,))


_CATALOG: Optional[dict] = None


def _catalog() -> dict:
    """The parameter catalog by key (read from the model once)."""
    global _CATALOG
    if _CATALOG is None:
        _CATALOG = {
            key: {
                "key": key,
                "unit": unit,
                "description": description,
                "choices": list(choices),
                "min": low,
                "min_open": low_open,
                "max": high,
                "max_open": high_open,
                "rule": rule,
            }
            for key, unit, description, choices, ((low, low_open), (high, high_open)), rule
            in _model._parameter_catalog()
        }
    return _CATALOG


def _plain(value: Any) -> Any:
    """Mappings and arrays as JSON-ready Python values."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _assignments(overrides: Mapping[str, Any]) -> list:
    return [f"{k.replace('__', '.')}={_yaml_value(v)}" for k, v in overrides.items()]


def _array(data: bytearray) -> np.ndarray:
    return np.frombuffer(data, dtype="<f8")


class Cycle:
    """A drive cycle: reference speed against time, optionally grade (by time or by distance).

    ``Cycle("wltc_class3b")`` is a built-in (see :meth:`built_in`), ``Cycle("run.csv")`` a CSV
    file (``time_s`` and ``speed_mps`` or ``speed_kmh``, optional ``grade_pct``). Bad files raise
    :class:`CycleFileError` with ``.source``, ``.line`` and ``.reason``.
    """

    __slots__ = ("_native",)

    def __init__(self, name_or_path: Union[str, os.PathLike] = DEFAULT_CYCLE, *, _native=None) -> None:
        self._native = _native if _native is not None else _model.Cycle(os.fspath(name_or_path))

    @classmethod
    def from_arrays(
        cls,
        time_s: Sequence[float],
        speed_mps: Optional[Sequence[float]] = None,
        grade_pct: Optional[Sequence[float]] = None,
        name: str = "arrays",
        *,
        speed_kmh: Optional[Sequence[float]] = None,
    ) -> "Cycle":
        """From one-dimensional arrays: times [s] strictly increasing, speeds finite, >= 0 and
        at most 360 km/h — ``speed_mps`` [m/s] or ``speed_kmh`` [km/h], one of them — grade [%].

        Checked as a CSV file is; an error's ``.line`` is the sample index + 2 (the header is
        line 1) and its message names the sample.
        """
        if (speed_mps is None) == (speed_kmh is None):
            raise ValueError(f"{name}: give one of speed_mps or speed_kmh")
        speed_column = "speed_mps" if speed_kmh is None else "speed_kmh"
        t = _float64_array("time_s", time_s)
        v = _float64_array(speed_column, speed_mps if speed_kmh is None else speed_kmh)
        columns = [t, v]
        header = f"time_s,{speed_column}"
        if grade_pct is not None:
            columns.append(_float64_array("grade_pct", grade_pct))
            header += ",grade_pct"
        lengths = {len(c) for c in columns}
        if len(lengths) != 1:
            raise ValueError(f"{name}: time_s, {speed_column} and grade_pct must have one length, got {[len(c) for c in columns]}")
        # repr() writes the shortest text that reads back as the same double: exact.
        lines = [header] + [",".join(repr(float(x)) for x in row) for row in zip(*columns)]
        try:
            native = _model.Cycle.from_csv_text("\n".join(lines) + "\n", name, name)
        except CycleFileError as e:
            if e.line is not None and e.line >= 2:
                e.args = (f"{name}: sample {e.line - 2}: {e.reason}",)
            raise
        return cls(_native=native)

    @classmethod
    def from_csv_text(cls, text: str, source: str = "<text>") -> "Cycle":
        """From CSV text, as a cycle file."""
        return cls(_native=_model.Cycle.from_csv_text(text, source))

    def with_route(self, path: Union[str, os.PathLike]) -> "Cycle":
        """This cycle on a route (CSV: ``distance_m`` with ``grade_pct`` or ``elevation_m``):
        grade by distance driven, as ``simulate --route``."""
        return Cycle(_native=self._native.with_route(os.fspath(path)))

    @staticmethod
    def built_in() -> dict:
        """``{name: description}`` of the built-in cycles."""
        return dict(_model.Cycle.built_in())

    @property
    def name(self) -> str:
        return self._native.name

    @property
    def time_s(self) -> np.ndarray:
        """Sample times [s]."""
        return _array(self._native._time_s())

    @property
    def speed_mps(self) -> np.ndarray:
        """Reference speed at each sample [m/s]."""
        return _array(self._native._speed_mps())

    @property
    def grade_rad(self) -> Optional[np.ndarray]:
        """Grade at each sample [rad], or None."""
        g = self._native._grade_rad()
        return None if g is None else _array(g)

    @property
    def duration_s(self) -> float:
        return self._native.duration_s

    @property
    def distance_m(self) -> float:
        return self._native.distance_m

    @property
    def phases(self) -> list:
        """``[(name, start_s, end_s), …]`` (WLTC's Low … Extra-high, …)."""
        return self._native.phases

    def __repr__(self) -> str:
        return repr(self._native)

    def __reduce__(self):
        return (_cycle_from_native, (self._native,))


def _cycle_from_native(native) -> Cycle:
    return Cycle(_native=native)


def _cycle(cycle: Union[Cycle, str, os.PathLike, None]) -> Cycle:
    if cycle is None:
        return Cycle(DEFAULT_CYCLE)
    return cycle if isinstance(cycle, Cycle) else Cycle(cycle)


def _columns(data: Optional[bytearray], steps: int) -> dict:
    if data is None:
        return {}
    table = _array(data).reshape(len(STEP_COLUMNS), steps)
    return {name: table[i] for i, name in enumerate(STEP_COLUMNS)}


def _frame_libraries(columns: Mapping[str, np.ndarray], library: str):
    if library == "pandas":
        import pandas  # optional: only this method needs it

        return pandas.DataFrame(dict(columns))
    import polars  # optional: only this method needs it

    return polars.DataFrame(dict(columns))


class SimResult:
    """A run: ``summary`` (the ``simulate --json`` keys; ``wall_time_s`` the drive's wall time)
    and ``columns`` (each step column, :data:`STEP_COLUMNS`, a float64 array, one per step)."""

    __slots__ = ("summary", "columns")

    def __init__(self, summary: dict, columns: dict) -> None:
        self.summary = summary
        self.columns = columns

    def __getitem__(self, column: str) -> np.ndarray:
        return self.columns[column]

    def to_numpy(self) -> np.ndarray:
        """The columns as one ``(steps, columns)`` array, in :data:`STEP_COLUMNS` order."""
        return np.column_stack([self.columns[c] for c in STEP_COLUMNS])

    def to_pandas(self):
        """The columns as a pandas DataFrame (needs pandas)."""
        return _frame_libraries(self.columns, "pandas")

    def to_polars(self):
        """The columns as a polars DataFrame (needs polars)."""
        return _frame_libraries(self.columns, "polars")

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"SimResult({s['cycle']}: {s['distance_km']:.3f} km, {s['wh_per_km']:.1f} Wh/km, "
            f"SOC {s['soc_start']:.4f} -> {s['soc_end']:.4f}, {s['steps']} steps)"
        )


def simulate(
    params: Optional[Params] = None,
    cycle: Union[Cycle, str, os.PathLike, None] = None,
    dt: float = 0.01,
    until_empty: bool = False,
    laps: int = 1,
    columns: bool = True,
) -> SimResult:
    """Drive ``cycle`` (default WLTC class 3b) with the PD driver, as ``ev_plant simulate``.

    ``dt`` is the step [s]; ``until_empty`` repeats the cycle until ``battery.soc_min``;
    ``laps`` drives it several times back to back; ``columns=False`` keeps only the summary
    (the drive then stores nothing per step). The GIL is released while driving; Ctrl-C raises
    ``KeyboardInterrupt`` within about 10 ms. A run whose columns would not fit in memory
    raises ``MemoryError`` before the first step.
    """
    params = params if params is not None else Params()
    summary, data, steps = _model._simulate(
        params._native, _cycle(cycle)._native, dt, until_empty, laps, columns
    )
    return SimResult(json.loads(summary), _columns(data, steps))


def perf(params: Optional[Params] = None, cycle: Union[Cycle, str, None] = None, dt: float = 0.01) -> dict:
    """The standard performance tests (0-50 and 0-100 km/h, top speed and its limit,
    gradeability, starting torque the cycle asks for, cruise at 50 km/h): the flat keys of a
    summary, ``None`` where a speed is not reached."""
    params = params if params is not None else Params()
    return json.loads(_model._perf(params._native, _cycle(cycle)._native, dt))


def _float64_array(name: str, values: Any) -> np.ndarray:
    array = np.ascontiguousarray(values, dtype=np.float64)
    if array.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {array.shape}")
    return array


class Plant(_model.Plant):
    """The plant for co-simulation: ``Plant(params, dt_s=0.01)`` at rest.

    ``step(accelerator, brake, grade_rad=0.0)`` advances one step and returns a :class:`Step`
    (attributes named as :data:`STEP_COLUMNS`: ``speed_mps``, ``motor_torque_nm``,
    ``pack_voltage_v``, ``pack_current_a``, ``soc``, ``limit_motor_power`` …).
    ``step_many`` runs whole pedal sequences; ``state`` is a copy of the whole state, and
    assigning one back rolls the plant back (MPC, RL; a state of another ``dt_s`` is refused).
    Pedals are fractions in [0, 1] and an extra grade is at most 45°: a pedal in percent
    (``step(50, 0)``), a steeper grade, NaN or infinite raise ``ValueError`` (docs/model.md,
    "Inputs"). A plant pickles (parameters, step and state), and may be shared between
    threads: each call has it to itself, one after another (a ``step_many`` in one thread,
    the GIL released, makes a call in another wait for it).
    """

    def __new__(cls, params: Optional[Params] = None, dt_s: float = 0.01):
        params = params if params is not None else Params()
        plant = super().__new__(cls, params._native, dt_s)
        plant._params = params
        return plant

    @property
    def params(self) -> Params:
        """The parameters the plant was made with."""
        return self._params

    def __reduce__(self):
        """Pickles as its parameters, step and whole state: the copy steps on bit for bit."""
        return (_restore_plant, (type(self), self._params, self.dt_s, self.state))

    def step_many(
        self,
        accelerator: Any,
        brake: Any,
        grade_rad: Any = None,
        columns: Optional[Sequence[str]] = None,
    ) -> dict:
        """Step through whole pedal sequences (arrays of one length, grade [rad] optional);
        returns ``{column: array}`` for ``columns`` (names of :data:`STEP_COLUMNS`; default
        all — ask for fewer when the run is long: each column is 8 bytes a step). Every
        value is checked first, as ``step`` checks it: a refused one raises ``ValueError``
        naming its index and leaves the plant as it was. Ctrl-C raises ``KeyboardInterrupt``
        within about 10 ms and rolls the plant back to where the call found it (no step of
        the call is kept)."""
        a = _float64_array("accelerator", accelerator)
        b = _float64_array("brake", brake)
        g = None if grade_rad is None else _float64_array("grade_rad", grade_rad)
        if len(b) != len(a) or (g is not None and len(g) != len(a)):
            lengths = [len(a), len(b)] + ([] if g is None else [len(g)])
            raise ValueError(f"accelerator, brake and grade_rad must have one length, got {lengths}")
        names, index = _column_indices("step_many", columns)
        raw = self._step_many(_le_bytes(a), _le_bytes(b), None if g is None else _le_bytes(g), index)
        out = np.frombuffer(raw, dtype="<f8").reshape(len(names), len(a))
        return {name: out[i] for i, name in enumerate(names)}


class Plants(_model.Plants):
    """N plants stepped together by one call (RL environments, MPC rollouts):
    ``Plants(params, n, dt_s=0.01)`` makes ``n`` lanes of one parameter set,
    ``Plants([params_0, params_1, …], dt_s=0.01)`` one lane per set; every lane steps bit for
    bit as a :class:`Plant` of its own would.

    ``step(accelerator, brake, grade_rad=None, columns=None)`` takes arrays of length ``n``
    (lane k's values at index k) and returns ``{column: array of n}`` for ``columns`` (names of
    :data:`STEP_COLUMNS`; default all). Every value is checked first, as ``Plant.step`` checks
    it: a refused one raises ``ValueError`` naming its lane, and no lane steps.
    ``get_state(lane)`` / ``set_state(lane, state)`` copy one lane's whole state out and back
    (a state of another ``dt_s`` is refused); ``reset(lane=None)``; ``speed_mps``, ``soc`` and
    ``t_s`` are arrays of the lanes.
    """

    def __new__(cls, params: Union[Params, Sequence[Params], None] = None, n: Optional[int] = None, dt_s: float = 0.01):
        if params is None or isinstance(params, Params):
            lanes = [params if params is not None else Params()] * (1 if n is None else n)
        else:
            lanes = list(params)
            if n is not None and n != len(lanes):
                raise ValueError(f"Plants: n = {n} but {len(lanes)} parameter sets")
        if not lanes:
            raise ValueError("Plants: at least one lane")
        return super().__new__(cls, [p._native for p in lanes], dt_s)

    def step(
        self,
        accelerator: Any,
        brake: Any,
        grade_rad: Any = None,
        columns: Optional[Sequence[str]] = None,
    ) -> dict:
        a = _float64_array("accelerator", accelerator)
        b = _float64_array("brake", brake)
        g = None if grade_rad is None else _float64_array("grade_rad", grade_rad)
        names, index = _column_indices("Plants.step", columns)
        raw = self._step(_le_bytes(a), _le_bytes(b), None if g is None else _le_bytes(g), index)
        out = np.frombuffer(raw, dtype="<f8").reshape(len(names), self.n)
        return {name: out[i] for i, name in enumerate(names)}

    @property
    def speed_mps(self) -> np.ndarray:
        return _array(self._speed_mps())

    @property
    def soc(self) -> np.ndarray:
        return _array(self._soc())

    @property
    def t_s(self) -> np.ndarray:
        return _array(self._t_s())


def _column_indices(what: str, columns: Union[str, Sequence[str], None]) -> tuple:
    """The names asked for (default all step columns) and their indices."""
    names = list(STEP_COLUMNS) if columns is None else [columns] if isinstance(columns, str) else list(columns)
    unknown = [c for c in names if c not in STEP_COLUMNS]
    if unknown:
        raise ValueError(f"{what}: unknown column(s) {unknown}; the columns are {list(STEP_COLUMNS)}")
    return names, [STEP_COLUMNS.index(c) for c in names]


def _restore_plant(cls, params: Params, dt_s: float, state: PlantState) -> Plant:
    plant = cls(params, dt_s)
    plant.state = state
    return plant


def _le_bytes(array: np.ndarray) -> bytes:
    """float64 values as the little-endian bytes the native loop reads."""
    return array.astype("<f8", copy=False).tobytes()


def _sweep_chunk(job: SweepJob, indices: list) -> str:
    """Evaluate some grid points (run by an executor's worker): a JSON list of points."""
    return job.evaluate_json(indices)


def _range_text(key: str, axis: Any) -> str:
    """One grid entry as ``--set`` takes it: a string as written, a tuple ``(start, stop, step)``
    as a range, a list (or 1-D array) as exactly its values, a number or bool as fixed."""
    if isinstance(axis, str):
        return axis
    if isinstance(axis, np.ndarray):
        if axis.ndim != 1:
            raise TypeError(f"grid[{key!r}]: an array of values must be one-dimensional, got shape {axis.shape}")
        axis = axis.tolist()
    if isinstance(axis, tuple):
        if len(axis) != 3:
            raise TypeError(f"grid[{key!r}]: a tuple is (start, stop, step), got {len(axis)} items; "
                            "give a list for a set of values")
        return ":".join(repr(_plain(x)) for x in axis)
    if isinstance(axis, list):
        return _yaml_value(axis)
    if isinstance(axis, (bool, int, float, np.generic)):
        return _yaml_value(axis)
    raise TypeError(f"grid[{key!r}]: {type(axis).__name__} is not a grid entry "
                    "(\"START:STOP:STEP\", (start, stop, step), [values], or one value)")


class SweepResult:
    """A sweep's result, as ``ev_plant sweep --json`` writes it: ``points`` (one dict per grid
    point: ``index``, the swept keys, every summary key, ``bound_by``, or ``error``), ``best``
    (the objective's verdict, or None) and ``spec`` (what was swept)."""

    __slots__ = ("_json", "table")

    def __init__(self, json_text: str, table: str) -> None:
        self._json = json.loads(json_text)
        self.table = table

    @property
    def points(self) -> list:
        return self._json["points"]

    @property
    def best(self) -> Optional[dict]:
        return self._json["best"]

    @property
    def spec(self) -> dict:
        return self._json["sweep"]

    @property
    def dt_check(self) -> Optional[dict]:
        """The step check (``dt_check=``), as the CLI's JSON ``dt_check``, or None."""
        return self._json.get("dt_check")

    def to_json(self) -> dict:
        """``{"sweep": …, "shard": None, "points": […], "best": …}``, the CLI's JSON."""
        return self._json

    def to_records(self) -> list:
        """One flat dict per point (nested groups dotted: ``off_cycle.time_s``)."""
        return [_flatten(p) for p in self.points]

    def to_pandas(self):
        """The points as a pandas DataFrame, nested keys dotted (needs pandas)."""
        import pandas  # optional: only this method needs it

        return pandas.DataFrame(self.to_records())

    def __str__(self) -> str:
        return self.table

    def __repr__(self) -> str:
        return f"SweepResult({len(self.points)} points, best={None if self.best is None else self.best.get('index')})"


def _flatten(point: Mapping[str, Any], prefix: str = "") -> dict:
    out = {}
    for k, v in point.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def sweep(
    params: Optional[Params] = None,
    grid: Union[Mapping[str, Any], Iterable[str]] = (),
    cycle: Union[Cycle, str, os.PathLike, None] = None,
    objective: Optional[str] = None,
    dt: float = 0.01,
    until_empty: bool = False,
    workers: Optional[int] = None,
    executor: Optional[Executor] = None,
    chunk_points: Optional[int] = None,
    dt_check: Union[str, float, Tuple[float, int], None] = None,
    dt_tolerance: Optional[float] = None,
) -> SweepResult:
    """Run the simulator over a grid, as ``ev_plant sweep``: the result equals its JSON.

    ``grid`` maps keys to ``"START:STOP:STEP"`` or ``(start, stop, step)`` (swept, STOP
    included), a list ``[v1, v2, …]`` (swept over exactly those values; for a table parameter
    such as ``motor.torque_curve_nm`` the list is its value) or a single value (fixed), in
    order; anything else raises ``TypeError``. Or ``"KEY=…"`` strings as ``--set``.
    ``objective``: ``"min|max KEY [subject to KEY OP NUMBER [and …]]"``.

    Without ``executor`` the points run on ``workers`` native threads (default: one per core),
    the GIL released; Ctrl-C stops and joins them and raises ``KeyboardInterrupt`` within about
    10 ms. With any ``concurrent.futures.Executor`` (a ``ProcessPoolExecutor``, a
    Dask ``distributed.Client.get_executor()``, …) chunks of points are submitted to it; the
    sweep job pickles, so workers may be other processes or machines with ``ev_plant``
    installed.

    ``dt_check`` (``"DT_FINE[:N]"``, a fine step, or ``(fine, n)``) re-runs a sample of points
    at the finer step, as ``--dt-check``; ``dt_tolerance`` as ``--dt-tolerance``: the result's
    :attr:`SweepResult.dt_check` holds the differences, and a ``UserWarning`` says when one is
    above the tolerance.
    """
    params = params if params is not None else Params()
    if isinstance(dt_check, tuple):
        dt_check = f"{float(dt_check[0])!r}:{int(dt_check[1])}"
    elif isinstance(dt_check, (int, float)):
        dt_check = repr(float(dt_check))
    if isinstance(grid, Mapping):
        sets = [f"{k}={_range_text(k, v)}" for k, v in grid.items()]
    else:
        sets = list(grid)
    job = SweepJob(
        params._native,
        sets,
        _cycle(cycle)._native,
        dt,
        until_empty,
        objective,
        dt_check,
        dt_tolerance,
    )
    if executor is None:
        result = SweepResult(*job.run(workers or os.cpu_count() or 1))
    else:
        n = job.points
        size = chunk_points or max(1, -(-n // (4 * (workers or os.cpu_count() or 1))))
        chunks = [list(range(i, min(i + size, n))) for i in range(0, n, size)]
        futures = [executor.submit(_sweep_chunk, job, chunk) for chunk in chunks]
        result = SweepResult(*job.finish([f.result() for f in futures]))
    warning = (result.dt_check or {}).get("warning")
    if warning:
        warnings.warn(warning, UserWarning, stacklevel=2)
    return result


def _log_text(log: Any, index: int) -> tuple:
    """A measured log as ``(source, CSV text)``: a file path, or a pandas DataFrame whose
    columns are named as ``ev_plant calibrate`` reads them (or mapped with ``maps``)."""
    if hasattr(log, "to_csv"):
        return (f"<DataFrame {index}>", log.to_csv(index=False))
    path = os.fspath(log)
    with open(path, encoding="utf-8") as f:
        return (path, f.read())


class Calibration:
    """A calibration problem, for a solver of one's own: :attr:`residuals` is the weighted
    residual vector ``ev_plant calibrate`` minimizes (docs/model.md "Calibration")."""

    __slots__ = ("_native",)

    def __init__(
        self,
        params: Optional[Params] = None,
        measured: Sequence[Any] = (),
        fit: Optional[Mapping[str, Sequence[float]]] = None,
        validate: Sequence[Any] = (),
        maps: Sequence[str] = (),
        skip_missing: bool = False,
        dt: float = 0.01,
    ) -> None:
        params = params if params is not None else Params()
        logs = [_log_text(m, i) for i, m in enumerate(measured)]
        held_out = [_log_text(m, i) for i, m in enumerate(validate, start=len(logs))]
        keys = [(k, float(lo), float(hi)) for k, (lo, hi) in (fit or {}).items()]
        self._native = _model.Calibration(
            params._native, logs, keys, held_out, list(maps), skip_missing, dt
        )

    @property
    def keys(self) -> list:
        return list(self._native.keys)

    @property
    def initial(self) -> np.ndarray:
        return np.array(self._native.initial)

    @property
    def bounds(self) -> tuple:
        lows, highs = self._native.bounds
        return (np.array(lows), np.array(highs))

    @property
    def evaluations(self) -> int:
        return self._native.evaluations

    def residuals(self, x: Sequence[float]) -> np.ndarray:
        return np.array(self._native.residuals([float(v) for v in x]))

    def run(self, max_evaluations: int = 400) -> tuple:
        """Fit as ``ev_plant calibrate`` does: ``(report dict, fitted Params)``."""
        report, fitted = self._native.run(max_evaluations)
        return json.loads(report), Params(_model.Params.from_text(fitted, "<calibrated>"))


def calibrate(
    params: Optional[Params] = None,
    measured: Sequence[Any] = (),
    fit: Optional[Mapping[str, Sequence[float]]] = None,
    validate: Sequence[Any] = (),
    maps: Sequence[str] = (),
    skip_missing: bool = False,
    dt: float = 0.01,
    max_evaluations: int = 400,
) -> tuple:
    """Fit parameters to measured drives, as ``ev_plant calibrate``: ``(report, fitted)``.

    ``measured`` and ``validate`` are CSV files or pandas DataFrames (``time_s``, ``speed_mps``
    and any of ``battery_power_w``, ``pack_current_a``, ``pack_voltage_v``, ``soc``, …);
    ``fit`` maps keys to ``(low, high)``. The report is the ``--json`` report as a dict (values,
    95 % intervals, correlation, identifiability, trips, validation); ``fitted`` the calibrated
    :class:`Params`. Bad input raises ``ValueError`` naming the file, line or key.
    """
    problem = Calibration(params, measured, fit, validate, maps, skip_missing, dt)
    return problem.run(max_evaluations)
