"""flexbeam from Python: flexible beams on a hub in rigid-body motion, by the full finite
element model, the modally reduced one and the geometrically nonlinear reference.

    import flexbeam
    s = flexbeam.Scenario.from_toml("scenarios/right_angle.toml")
    s.set("motion.omega_s", 4.0)
    r = s.run()
    r["full"]["beam1_end_v"]        # numpy array, m, at the sample times r.t
    r.summary["models"]["full"]     # the dict of summary.json

The numbers are the command line's: the same library computes them (the CSV files hold them
to ten significant digits). Long calls release the GIL, so threads run scenarios in parallel.
Errors in a scenario raise `ScenarioError` (a `ValueError`) with the command line's message
and its `file`, `key` and `problem`.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Mapping
from typing import Any, Callable, Iterator, Optional, Sequence, Union

import numpy as np

from . import _native
from ._native import ScenarioError, SimulationError

__all__ = ["Scenario", "Result", "ModelResult", "ScenarioError", "SimulationError", "compare"]
__version__ = _native.__version__

Progress = Callable[[str, int, int], Any]


class Scenario:
    """A scenario: the structure, material, motion and run of a TOML file, validated."""

    __slots__ = ("_native",)

    def __init__(self, native: _native.Scenario):
        self._native = native

    @classmethod
    def from_toml(cls, source: Union[str, os.PathLike]) -> "Scenario":
        """Reads a TOML file (a path) or TOML text."""
        return cls(_native.Scenario.from_toml(os.fspath(source)))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Scenario":
        """A scenario from a dict with the TOML file's keys, e.g.
        `{"beam": [{"length": 10.0, "angle_deg": 0.0}], "motion": {...}}`."""
        return cls(_native.Scenario.from_dict(dict(d)))

    def to_toml(self) -> str:
        """The scenario as TOML text (the keys given; defaults are not filled in)."""
        return self._native.to_toml()

    def to_dict(self) -> dict:
        """The scenario's keys as a dict (`from_dict` takes it back)."""
        return self._native.to_dict()

    def set(self, key: Union[str, Mapping[str, Any]], value: Any = None) -> "Scenario":
        """Sets one key by the sweep's key path (`beam[2].length`, `motion.omega_s`,
        `simulation.models`), or several from a dict `{path: value}`, validates once, and
        returns the scenario; on an error it raises `ScenarioError` and the scenario is
        unchanged."""
        if isinstance(key, Mapping):
            self._native.set_many(list(key.items()))
        else:
            self._native.set_many([(key, value)])
        return self

    def copy(self) -> "Scenario":
        """An independent copy (to vary with `set`)."""
        return Scenario(self._native.copy())

    __copy__ = copy

    @property
    def name(self) -> str:
        return self._native.name

    @property
    def file(self) -> str:
        """The file that names the scenario in messages (`<string>`, `<dict>` if none)."""
        return self._native.file

    @property
    def dofs(self) -> int:
        """The full model's degrees of freedom."""
        return self._native.dofs

    @property
    def is_auto(self) -> bool:
        """True when the file leaves the model to flexbeam (`simulation.model = "auto"`)."""
        return self._native.is_auto

    def __repr__(self) -> str:
        return self._native.__repr__()

    def run(
        self,
        models: Optional[Sequence[str]] = None,
        progress: Union[None, bool, Progress] = None,
        set: Optional[Mapping[str, Any]] = None,
    ) -> "Result":
        """Runs the models (an `auto` file runs its plan, then the model chosen, as `flexbeam
        run` does). `models` replaces the file's `simulation.models` and `set` sets keys
        (`{"beam[1].length": 6.0}`) for this run only, the scenario left as it is: the cheapest
        way to run a sweep's or an optimiser's points from threads. `progress` is a callable
        `(model, step, steps)` called about a hundred times a model, or True for a tqdm bar."""
        items = list(set.items()) if set else []
        if models is not None:
            items.append(("simulation.models", list(models)))
        if progress is None:
            raw = self._native.run(None, items or None)
        else:
            callback, close = _progress(progress)
            try:
                raw = self._native.run(callback, items or None)
            finally:
                close()
        result = Result(raw)
        if result.failed:
            warnings.warn("; ".join(result.failed), RuntimeWarning, stacklevel=2)
        return result

    def modes(self, omega: Union[None, float, Sequence[float]] = None, count: int = 6) -> dict:
        """The `count` lowest frequencies (rad/s) at spin rate `omega` (rad/s, or a sequence of
        them; default the motion's peak): the dict `flexbeam modes --json` prints, with a
        `spectra` entry per spin rate and model (stiffened, unstiffened), each with
        `frequency_rad_s` (Coriolis coupling included), `frequency_no_coriolis_rad_s`,
        `damping_ratio` and `mode_growth_rates_1_s`, and the critical speeds."""
        omegas = None if omega is None else [float(w) for w in np.atleast_1d(omega)]
        return self._native.modes(omegas, count)

    def static(self, omega: Optional[float] = None) -> dict:
        """The steady deflection at spin rate `omega` of each static model (stiffened,
        unstiffened, K alone): `{model: {"values": {"beam1_end_v": m, ...}, "stable": bool}}`."""
        return self._native.static(omega)

    def linearize(
        self, modes: Optional[Union[int, str]] = None, omega: float = 0.0, tolerance: Optional[float] = None
    ) -> dict:
        """The state-space plant `x' = A x + B u, y = C x + D u` of a hub with inertia (`[hub]`,
        profile "torque") at rest, from the hub torque (N m) to `hub_theta`, `hub_omega` and the
        beam ends' `_v`, `_u`: `A`, `B`, `C`, `D` (numpy) and the `states`, `inputs`, `outputs`
        they name; in the full basis, or in that of the rigid rotation and `modes` flexible
        modes (what `flexbeam linearize` writes; python-control's `ss(A, B, C, D)` takes it).
        `modes="auto"` takes the fewest modes whose response to the file's own torque is within
        `tolerance` (default: an auto file's, else 1e-3) of the full plant's, and says so in
        `modes_auto`, as `--modes auto`. With `omega` (rad/s, not 0) the plant about that steady
        spin (a fixed pivot, no gravity), as `flexbeam linearize --omega`. About a fixed pivot
        under gravity, at rest held at its starting angle (gravity's pendulum stiffness in it)."""
        return self._native.linearize(modes, omega, tolerance)

    def plan(self) -> dict:
        """The plan of an `auto` file: the model, mesh, step and basis chosen for its tolerance,
        with the error estimates (the dict `flexbeam plan` prints)."""
        return self._native.plan()

    def matrices(self) -> dict:
        """The stiffened full model's matrices: `mass`, `gyroscopic`, `stiffness`,
        `geometric` (a list), `centrifugal`, `damping` as scipy.sparse CSR matrices when scipy is
        installed (else `(i, j, v, shape)` tuples of numpy arrays), the load vectors `loads`, and
        the DOF map (`dof_map`, `nodes`, `clamped`, `elements`), as `flexbeam export` writes."""
        raw = self._native.matrices()
        for key in ("mass", "gyroscopic", "stiffness", "centrifugal", "damping"):
            raw[key] = _sparse(raw[key])
        if raw.get("geometric") is not None:
            raw["geometric"] = [_sparse(m) for m in raw["geometric"]]
        raw["loads"] = np.asarray(raw["loads"], dtype=float)
        return raw


class ModelResult(Mapping):
    """One model's time histories: `result["beam1_end_v"]` is a numpy array (m), one entry per
    sample at `result.t`; the columns are those of the model's CSV file. Each column is copied
    out of the run when first read, once."""

    def __init__(self, native: _native.Response):
        self._native = native
        self._columns: Optional[list] = None
        self._read: dict = {}

    @property
    def columns(self) -> list:
        """The CSV's header: `t`, each point's `_v`, `_u`, each beam root's `_M`, `_Q`, `_N`."""
        if self._columns is None:
            self._columns = self._native.columns
        return self._columns

    @property
    def status(self) -> str:
        """"ok", or "diverged at t = ... s"."""
        return self._native.status

    @property
    def warnings(self) -> list:
        return self._native.warnings

    @property
    def step_errors(self) -> dict:
        """Each beam end's estimated time-step error in v, m: the steps' local errors summed, as
        `summary.json`'s `v_step_error_m`."""
        return self._native.step_errors

    @property
    def shape(self) -> Optional[dict]:
        """Every node's displacement (frames x nodes x 2, along the hub axes) at `shape["t"]`,
        when `output.shape` asks for it."""
        return self._native.shape()

    @property
    def t(self) -> np.ndarray:
        """Sample times, s."""
        return self["t"]

    def __getitem__(self, column: str) -> np.ndarray:
        found = self._read.get(column)
        if found is None:
            found = self._native.column_named(column)
            if found is None:
                raise KeyError(f"{column!r}: not a column; the columns are {', '.join(self.columns)}")
            self._read[column] = found
        return found

    def __iter__(self) -> Iterator[str]:
        return iter(self.columns)

    def __len__(self) -> int:
        return len(self.columns)

    def to_numpy(self) -> np.ndarray:
        """All columns as one array, one row per sample."""
        return self._native.data().T

    def to_pandas(self):
        """The columns as a pandas DataFrame indexed by t (needs pandas)."""
        import pandas as pd

        data = self._native.data()
        return pd.DataFrame(data[1:].T, index=pd.Index(data[0], name="t"), columns=self.columns[1:])

    def __repr__(self) -> str:
        return f"ModelResult({len(self.t)} samples, {len(self.columns)} columns, {self.status})"


class Result(Mapping):
    """A run's results: `result["full"]`, `["reduced"]`, `["nonlinear"]` (those that ran) as
    `ModelResult`s, `result.summary` (the dict of summary.json), `result.failed` (messages of the
    models that could not run)."""

    def __init__(self, native: _native.Run):
        self._native = native
        self._models: dict = {}
        self._summary: Optional[dict] = None

    @property
    def name(self) -> str:
        return self._native.name

    @property
    def failed(self) -> list:
        """The messages of the models that could not be built or integrated."""
        return self._native.failed

    @property
    def run_s(self) -> float:
        """Wall-clock of the library's run (plan included), s; the call's own cost is the rest."""
        return self._native.run_s

    @property
    def summary(self) -> dict:
        """The dict of summary.json (made on first use)."""
        if self._summary is None:
            self._summary = json.loads(self._native.summary_json())
        return self._summary

    @property
    def nodes(self) -> np.ndarray:
        """The undeformed node positions in the hub frame, m (nodes x 2)."""
        return np.asarray(self._native.nodes, dtype=float)

    @property
    def beams(self) -> dict:
        """Each beam's nodes, from its root."""
        return self._native.beams

    @property
    def t(self) -> np.ndarray:
        """The sample times of the first model that ran, s."""
        return self[self.models[0]].t

    @property
    def models(self) -> list:
        return self._native.models

    def __getitem__(self, model: str) -> ModelResult:
        found = self._models.get(model)
        if found is None:
            native = self._native.response(model)
            if native is None:
                ran = ", ".join(self.models) or "none"
                raise KeyError(f"{model!r}: this run has no such model (it ran: {ran})")
            found = self._models[model] = ModelResult(native)
        return found

    def __iter__(self) -> Iterator[str]:
        return iter(self.models)

    def __len__(self) -> int:
        return len(self.models)

    def to_pandas(self):
        """All models in one DataFrame indexed by t, with (model, column) columns (needs pandas)."""
        import pandas as pd

        return pd.concat({k: self[k].to_pandas() for k in self.models}, axis=1)

    def __repr__(self) -> str:
        return f"Result({self.name!r}, models {self.models})"


class _Compare:
    """The studies of `flexbeam compare`, on a scenario (an `auto` file's planned one)."""

    @staticmethod
    def accuracy(scenario: Scenario, max_modes: int = 6) -> dict:
        """Every cheaper model against the nonlinear reference: `rows` of `label`, `model`,
        `dofs`, `dt`, `time_s`, `max_error_m`, `mean_error_m` and `status`, with the reference,
        its own estimated error and the point and peak they are measured at."""
        return scenario._native.accuracy(max_modes)

    @staticmethod
    def full_vs_reduced(scenario: Scenario) -> dict:
        """The paper's Table 2 row of a scenario: the full and reduced models timed side by side
        (`full_s`, `reduced_s`, `speedup`, medians), their DOFs and basis, and their largest
        difference at the beam end that deflects most (`max_abs_diff_m`, `rel_diff`)."""
        return scenario._native.full_vs_reduced()

    @staticmethod
    def stiffening(scenario: Scenario) -> dict:
        """The paper's Fig. 6: the full model with and without the motion-induced stiffening
        (`stiffened`, `unstiffened`: ModelResults), the statics at the peak spin `omega` of
        each static model, and the critical speeds."""
        raw = scenario._native.stiffening()
        raw["stiffened"], raw["unstiffened"] = ModelResult(raw["stiffened"]), ModelResult(raw["unstiffened"])
        return raw

    @staticmethod
    def elements(scenario: Scenario, elements: Sequence[int]) -> dict:
        """Mesh convergence: the full model (the nonlinear one when the file runs it alone) at
        each element count of beam 1 (ascending): `parameter`, `dofs`, per output point
        `diff_to_finest_m` and `observed_order` (numpy arrays), and `responses` (ModelResults)."""
        return _levels(scenario._native.elements([int(n) for n in elements]))

    @staticmethod
    def time_steps(scenario: Scenario, dts: Optional[Sequence[float]] = None) -> dict:
        """Time-step convergence, as `elements`, at each dt (descending; default the command
        line's five)."""
        return _levels(scenario._native.time_steps(None if dts is None else [float(d) for d in dts]))


compare = _Compare()


def _levels(raw: dict) -> dict:
    raw["responses"] = [ModelResult(r) for r in raw["responses"]]
    return raw


def _sparse(m: Optional[dict]):
    if m is None:
        return None
    i, j, v = (np.asarray(m[k]) for k in ("i", "j", "v"))
    shape = (m["rows"], m["cols"])
    try:
        from scipy.sparse import csr_matrix
    except ImportError:
        return (i, j, v.astype(float), shape)
    return csr_matrix((v.astype(float), (i, j)), shape=shape)


def _progress(progress):
    """The callback for `run` and how to close it: a callable as given, True for a tqdm bar."""
    if progress is None or progress is False:
        return None, lambda: None
    if progress is True:
        try:
            from tqdm import tqdm
        except ImportError:
            raise ImportError("progress=True needs tqdm (pip install tqdm); or pass a callable") from None
        bars: dict = {}

        def show(model: str, step: int, steps: int) -> None:
            bar = bars.get(model)
            if bar is None:
                bar = bars[model] = tqdm(total=steps, desc=model, unit="step")
            bar.update(step - bar.n)

        def close() -> None:
            for bar in bars.values():
                bar.close()

        return show, close
    return progress, lambda: None
