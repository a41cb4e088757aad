"""emt from Python: simulate netlists, run the DVR case studies, sweep them, analyse THD.

The work is done by the Rust crates of emt (the same code as the `emt` command line), through the
extension module `emt._emt`; this module only shapes arguments and results. Waveforms are numpy
float64 arrays. Simulations release the GIL (threads run simulations at the same time) and stop
with ``KeyboardInterrupt`` on Ctrl-C. See docs/python.md.
"""

from __future__ import annotations

import json
import os
import warnings as _warnings
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Union

from . import _emt
from ._emt import CaseError, NetlistError, SimulationError

__all__ = [
    "CaseError",
    "NetlistError",
    "SimulationError",
    "Netlist",
    "Result",
    "simulate",
    "load",
    "run_case",
    "check",
    "sweep",
    "SweepTable",
    "thd",
    "design_imc",
    "design_imc_pid",
    "design_cohen_coon",
]
__version__ = _emt.__version__

PathLike = Union[str, "os.PathLike[str]"]
Progress = Optional[Callable[[float, float], Any]]


class Result:
    """Waveforms of a run: ``time`` (s) and one array per probe, ``result["v(a)"]``.

    ``names`` lists the probes in column order; ``stats`` holds the engine's counts (steps,
    factorisations, ...) and the wall time (s); ``meas`` the ``.meas`` results of a netlist run
    (None for a measurement without a value); ``summary`` the ``summary.json`` content of a case
    run.
    """

    def __init__(self, time, names, columns, stats=None, meas=None, summary=None):
        self.time = time
        self.names: List[str] = list(names)
        self._columns = dict(zip(self.names, columns))
        self.stats: Dict[str, Any] = stats or {}
        self.meas: Dict[str, Optional[float]] = meas or {}
        self.summary: Optional[Dict[str, Any]] = summary

    def __getitem__(self, name: str):
        try:
            return self._columns[name]
        except KeyError:
            low = name.strip().lower()
            if low in self._columns:
                return self._columns[low]
            raise KeyError(f"no probe {name!r}; the probes are {self.names}") from None

    def __contains__(self, name: str) -> bool:
        return name in self._columns or name.strip().lower() in self._columns

    def __iter__(self):
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.time)

    def __repr__(self) -> str:
        span = f"{self.time[0]:g} .. {self.time[-1]:g} s" if len(self.time) else "no rows"
        return f"<emt.Result {len(self.time)} rows ({span}), probes {self.names}>"

    def to_pandas(self):
        """A DataFrame indexed by time (s), one column per probe (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Result.to_pandas() needs pandas: pip install pandas") from e
        df = pd.DataFrame(self._columns, columns=self.names, index=self.time, copy=False)
        df.index.name = "time"
        return df


def _source(netlist: Union[PathLike, str]):
    """(text or path, is_text): a string with a line break is netlist text, anything else a path."""
    if isinstance(netlist, str) and "\n" in netlist:
        return netlist, True
    return os.fspath(netlist), False


def _pairs(d: Optional[Mapping[str, float]], what: str):
    if d is None:
        return []
    if not isinstance(d, Mapping):
        raise TypeError(f"{what} must be a dict of name -> number")
    return [(str(k), float(v)) for k, v in d.items()]


def _warn(messages: Iterable[str]) -> None:
    for m in messages:
        _warnings.warn(m, stacklevel=3)


def simulate(
    netlist: Union[PathLike, str],
    *,
    probes: Optional[Sequence[str]] = None,
    tstop: Optional[float] = None,
    dt: Optional[float] = None,
    params: Optional[Mapping[str, float]] = None,
    init: Optional[Mapping[str, float]] = None,
    progress: Progress = None,
    every_step: bool = False,
) -> Result:
    """Simulate a netlist as ``emt sim`` does and return its waveforms.

    netlist: a file path, or netlist text (a string with a line break).
    probes: ``["v(a)", "v(a,b)", "i(r1)"]``; default the netlist's ``.save``/``.probe``/``.print``,
        else every top-level node voltage.
    tstop, dt: stop time and step, s (default: the ``.tran`` line).
    params: top-level ``.param`` overrides, ``{"rload": 10.0}``.
    init: initial node voltages, V, as ``.ic`` lines (UIC): ``{"out": 1.0}``. Without them the
        run starts as ``emt sim`` starts it: from the DC operating point for a ``.tran`` without
        UIC, else from the elements' initial conditions.
    progress: called as ``progress(t, tstop)`` about every 50 ms of wall time and at the end.
    every_step: a row at every step of the chosen step, not only every ``.tran`` TSTEP
        (``emt sim --every-step``).

    Raises NetlistError (bad netlist or settings), SimulationError (failed run, with ``.time`` and
    ``.where``), KeyboardInterrupt (Ctrl-C).
    """
    src, is_text = _source(netlist)
    if isinstance(probes, str):
        probes = [probes]
    r = _emt.simulate(
        src,
        is_text,
        [str(p) for p in (probes or [])],
        None if tstop is None else float(tstop),
        None if dt is None else float(dt),
        _pairs(params, "params"),
        _pairs(init, "init"),
        progress,
        bool(every_step),
    )
    _warn(r["warnings"])
    return Result(r["time"], r["names"], r["columns"], r["stats"], r["meas"])


class Netlist:
    """A validated netlist (``emt.load``): ``nodes`` (top-level, in order of appearance),
    ``all_nodes``, ``elements`` (full names), ``title``, ``tran`` (dict or None), ``probes``;
    ``simulate(...)`` runs it with its parameters, overridden per call by ``params=``."""

    def __init__(self, netlist, params, info):
        self._source = netlist
        self.params: Dict[str, float] = dict(params or {})
        self.title: str = info["title"]
        self.nodes: List[str] = info["nodes"]
        self.all_nodes: List[str] = info["all_nodes"]
        self.elements: List[str] = info["elements"]
        self.tran: Optional[Dict[str, Optional[float]]] = info["tran"]
        self.probes: List[str] = info["probes"]

    def simulate(self, *, params: Optional[Mapping[str, float]] = None, **kw) -> Result:
        """``emt.simulate`` of this netlist; ``params`` update the load-time ones for this call."""
        merged = dict(self.params)
        merged.update(params or {})
        return simulate(self._source, params=merged, **kw)

    def __repr__(self) -> str:
        return f"<emt.Netlist {self.title!r}: {len(self.elements)} elements, nodes {self.nodes}>"


def load(netlist: Union[PathLike, str], params: Optional[Mapping[str, float]] = None) -> Netlist:
    """Read and validate a netlist (path or text) with optional ``.param`` overrides."""
    src, is_text = _source(netlist)
    info = _emt.load(src, is_text, _pairs(params, "params"))
    _warn(info["warnings"])
    return Netlist(netlist, params, info)


def _sets(set: Union[None, Mapping[str, Any], Sequence[str]]) -> List[str]:
    """`set=` as ``--set KEY=VALUE`` texts: a dict {key: value} or a list of "key=value"."""
    if set is None:
        return []
    if isinstance(set, Mapping):
        out = []
        for k, v in set.items():
            if isinstance(v, bool):
                v = "true" if v else "false"
            out.append(f"{k}={v}")
        return out
    if isinstance(set, str):
        return [set]
    return [str(s) for s in set]


def run_case(
    case_file: PathLike,
    set: Union[None, Mapping[str, Any], Sequence[str]] = None,
    outdir: Optional[PathLike] = None,
    *,
    progress: Progress = None,
) -> Dict[str, Any]:
    """Run a case file (``study = "dvr"`` or ``"tank"``) as ``emt run`` does; returns the
    ``summary.json`` content (a dict; a DVR case's has ``waveform_hash``) and, under
    ``"waveforms"``, a ``Result``: a DVR case's decimated waveforms, a tank case's levels
    (``level_pid_cm``, ...) and valve positions (``valve_pid_percent``, ...) on its integration grid.

    set: overrides as ``emt run --set``: ``{"fault.resistance": 0.66}`` or ``["controller.kind=pi"]``.
    outdir: also write the files ``emt run -o OUTDIR`` writes to ``OUTDIR/<case>/`` (the same
        code): a DVR case's ``summary.json``, ``waveforms.csv``, ``waveforms.cfg``/``.dat`` and
        figures (``load_voltage.png``, ``spectrum.png``, ``itic.png``, ``phase_a.png``,
        ``inverter_dc.png``); a tank case's ``summary.json``, ``traces.csv``, ``levels.png``,
        ``valves.png``.
    progress: ``progress(t, t_stop)`` during a DVR run (a tank run reports nothing).
    """
    r = _emt.run_case(
        os.fspath(case_file),
        _sets(set),
        None if outdir is None else os.fspath(outdir),
        progress,
    )
    summary = json.loads(r["summary"])
    summary["waveforms"] = Result(r["time"], r["names"], r["columns"], summary=dict(summary))
    return summary


def check(
    cases: Union[PathLike, Sequence[PathLike]],
    set: Union[None, Mapping[str, Any], Sequence[str]] = None,
    jobs: Optional[int] = None,
) -> List[Dict[str, Any]]:
    """Run DVR case files in parallel as ``emt check`` does; one dict per acceptance criterion
    (case, controller, criterion, value, limit, passed)."""
    if isinstance(cases, (str, os.PathLike)):
        cases = [cases]
    paths = [os.fspath(c) for c in cases]
    rows = []
    for text in _emt.check(paths, _sets(set), jobs):
        s = json.loads(text)
        for c in s["criteria"]:
            rows.append(
                {
                    "case": s["case"],
                    "controller": s["controller"],
                    "criterion": c["name"],
                    "value": c["value"],
                    "limit": c["limit"],
                    "passed": c["passed"],
                }
            )
    return rows


def _spec(v: Any) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, Iterable):
        return ",".join(str(x) for x in v)
    return str(v)


class SweepTable(list):
    """The rows of a sweep (a list of dicts, one per run in table order: the parameter columns, the
    value columns, ``status``, ``error``, ``wall_time_s``). A random sweep also has ``samples``,
    ``seed`` and ``statistics`` (per grid point and value column: n, missing, mean, sd, q02, q98,
    min, max), as in ``sweep.json``; a grid sweep has None there."""

    samples: Optional[int] = None
    seed: Optional[int] = None
    statistics: Optional[List[Dict[str, Any]]] = None
    quantile_definition: Optional[str] = None

    def to_pandas(self):
        """The rows as a DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(list(self))


def sweep(
    case_or_netlist: PathLike,
    params: Mapping[str, Any],
    set: Union[None, Mapping[str, Any], Sequence[str]] = None,
    jobs: Optional[int] = None,
    samples: Optional[int] = None,
    seed: Optional[int] = None,
    *,
    as_frame: bool = False,
    max_steps: Optional[float] = None,
):
    """A sweep as ``emt sweep`` does (the same runs and rows): of a DVR case (a ``.toml`` file,
    over its dotted keys) or of a netlist (any other file, over its top-level ``.param``s, keeping
    its ``.meas tran`` results). Returns a ``SweepTable`` (the rows of ``sweep.json``; grid
    parameters form a full grid, the first varying slowest) or (``as_frame``) a DataFrame.

    params: {key: spec}, spec as ``--param KEY=SPEC``: grid ``"0.2:1.0:5"``, ``"log:1e-3:1:4"`` or
        a list of values ``[0.5, 1.0]``; random ``"uniform:LOW:HIGH"``,
        ``"normal:MEAN:SD[:LOW:HIGH]"``, ``"choice:a,b,c"``.
    set: fixed overrides of every run, as ``--set`` (a netlist: ``{"name": value}``).
    samples, seed: random samples per grid point and their seed (default 0), as
        ``--samples``/``--seed``: sample i depends only on the seed and i.
    max_steps: a netlist run of more steps is an error row (default as ``emt sweep``).
    """
    specs = [f"{k}={_spec(v)}" for k, v in params.items()]
    text, warns = _emt.sweep(
        os.fspath(case_or_netlist),
        specs,
        _sets(set),
        None if jobs is None else int(jobs),
        None if samples is None else int(samples),
        None if seed is None else int(seed),
        None if max_steps is None else float(max_steps),
    )
    _warn(warns)
    data = json.loads(text)
    if isinstance(data, dict):
        table = SweepTable(data["rows"])
        table.samples = data["samples"]
        table.seed = data["seed"]
        table.statistics = data["statistics"]
        table.quantile_definition = data["quantile_definition"]
    else:
        table = SweepTable(data)
    if as_frame:
        return table.to_pandas()
    return table


def thd(
    time,
    values,
    f0: float = 50.0,
    cycles: int = 1,
    start: Optional[float] = None,
    *,
    mode: str = "powergui",
    max_freq: Optional[float] = None,
    max_order: int = 50,
) -> Dict[str, Any]:
    """FFT/THD of ``values`` sampled at ``time`` as ``emt thd`` does (the keys of ``emt thd --json``):
    the window of ``cycles`` cycles of ``f0`` starts at the last sample at or before ``start``
    (default: the first sample); ``mode`` "powergui" (every bin above the fundamental up to
    ``max_freq``) or "harmonic" (harmonics 2..max_order)."""
    import numpy as np

    t = np.ascontiguousarray(time, dtype=np.float64)
    v = np.ascontiguousarray(values, dtype=np.float64)
    return _emt.thd(
        t,
        v,
        float(f0),
        int(cycles),
        None if start is None else float(start),
        mode,
        None if max_freq is None else float(max_freq),
        int(max_order),
    )


def _coeffs(c, what: str) -> List[float]:
    """Coefficients as a list of floats: a sequence, or a text "1 333.33 1.6667e7" as ``emt design``
    takes them (spaces and/or commas)."""
    if isinstance(c, str):
        parts = [t for t in c.replace(",", " ").split() if t]
        try:
            return [float(t) for t in parts]
        except ValueError as e:
            raise ValueError(f"{what}: {e}") from None
    if isinstance(c, (int, float)):
        return [float(c)]
    return [float(x) for x in c]


def design_imc(
    plant_num,
    plant_den,
    lambda_: float,
    *,
    delay: float = 0.0,
    order: Optional[int] = None,
) -> Dict[str, Any]:
    """IMC for ``G(s) e^(-delay s)`` as ``emt design imc`` does; returns the object of
    ``emt design imc --json`` (step metrics, margins, Ms/Mt, controller and q(s) coefficients).

    plant_num, plant_den: coefficients in descending powers of s (a list, or a text as
        ``--plant-num``); lambda_: the filter time constant, s; order: the filter order (default:
        the smallest that makes q(s) proper). Raises ValueError for a design that cannot be made.
    """
    return json.loads(
        _emt.design_imc(
            _coeffs(plant_num, "plant_num"),
            _coeffs(plant_den, "plant_den"),
            float(delay),
            float(lambda_),
            None if order is None else int(order),
        )
    )


def design_imc_pid(
    k: float, tau: float, theta: float, lambda_: float, form: str = "pid"
) -> Dict[str, Any]:
    """IMC-PID for ``k e^(-theta s)/(tau s + 1)`` as ``emt design imc-pid`` does (the object of its
    ``--json``); form "pi", "pid" or "pid-filter"."""
    return json.loads(
        _emt.design_imc_pid(float(k), float(tau), float(theta), float(lambda_), str(form))
    )


def design_cohen_coon(k: float, tau: float, theta: float, form: str = "pid") -> Dict[str, Any]:
    """Cohen-Coon for ``k e^(-theta s)/(tau s + 1)`` as ``emt design cohen-coon`` does (the object
    of its ``--json``); form "pi" or "pid"."""
    return json.loads(_emt.design_cohen_coon(float(k), float(tau), float(theta), str(form)))
