"""The Python package against the command line: the same numbers for every shipped scenario, the
same error messages, a sweep from Python threads equal to `flexbeam sweep`, and runs in threads
that overlap (the GIL released).

Run from the repository root after `cargo build --release` and `pip install ./crates/flexbeam-py`:
    python -m pytest crates/flexbeam-py/tests
"""

import csv
import glob
import json
import math
import os
import subprocess
import threading
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import flexbeam

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
FLEXBEAM = os.environ.get("FLEXBEAM", os.path.join(ROOT, "target", "release", "flexbeam"))
SCENARIOS = sorted(glob.glob(os.path.join("scenarios", "**", "*.toml"), root_dir=ROOT, recursive=True))
# Wall-clock times in summary.json, different in every run.
TIMINGS = {"assembly_s", "integration_s", "recovery_s", "reduction_s", "planning_s", "time_s"}


@pytest.fixture(autouse=True)
def at_the_repository_root(monkeypatch):
    """Paths as the command line is given them, from the repository root."""
    monkeypatch.chdir(ROOT)


def cli(*args, check=True):
    return subprocess.run([FLEXBEAM, *args], cwd=ROOT, capture_output=True, text=True, check=check)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def ten_digits(x):
    """x as the CSV files write it (`{:.9e}`), read back."""
    return float(f"{x:.9e}")


def without_timings(value):
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if k not in TIMINGS and not k.endswith("_time_s")}
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


@pytest.mark.parametrize("path", SCENARIOS)
def test_every_shipped_scenario_gives_the_command_lines_numbers(path, tmp_path):
    """Every column of every model's CSV, to its ten digits, and summary.json but for its times."""
    done = cli("run", path, "--out", str(tmp_path), "-q", check=False)
    if done.returncode == 2:  # a file shipped to show a refusal: the same words
        with pytest.raises(flexbeam.ScenarioError) as e:
            flexbeam.Scenario.from_toml(path)
        assert done.stderr.strip() == f"error: {e.value}"
        return
    # ok, a model that failed (the others written), diverged (reported), tolerance not met
    assert done.returncode in (0, 1, 3, 4), done.stderr
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = flexbeam.Scenario.from_toml(os.path.join(ROOT, path)).run()
    folder = tmp_path / result.name
    summary = json.loads((folder / "summary.json").read_text())
    assert without_timings(result.summary) == without_timings(summary)
    failed = [m for m, entry in summary["models"].items() if entry["status"] == "failed"]
    assert (done.returncode == 1) == bool(failed) == bool(caught), done.stderr
    assert sorted(result) == sorted(m for m in summary["models"] if m not in failed)
    for model in result:
        header, rows = read_csv(folder / f"{model}.csv")
        ours = result[model]
        assert ours.columns == header
        assert len(ours.t) == len(rows)
        for j, column in enumerate(header):
            theirs = np.array([float(r[j]) for r in rows])
            mine = np.array([ten_digits(x) for x in ours[column]])
            assert np.array_equal(mine, theirs), f"{path} {model} {column}"
        # The step's error estimates are summary.json's, point by point.
        points = summary["models"][model]["points"]
        assert ours.step_errors == {p: e["v_step_error_m"] for p, e in points.items() if "v_step_error_m" in e}


def test_a_bad_key_raises_the_command_lines_message(tmp_path):
    text = open(os.path.join(ROOT, "scenarios", "right_angle.toml")).read().replace("length = 10.0", "length = -1.0", 1)
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    with pytest.raises(flexbeam.ScenarioError) as e:
        flexbeam.Scenario.from_toml(str(bad))
    done = cli("run", str(bad), "--out", str(tmp_path), check=False)
    assert done.returncode == 2
    assert done.stderr.strip() == f"error: {e.value}"
    assert isinstance(e.value, ValueError)
    assert e.value.key == "beam[1].length" and e.value.file == str(bad)
    assert "must be positive" in e.value.problem


def test_set_validates_and_leaves_the_scenario_unchanged_on_an_error():
    s = flexbeam.Scenario.from_toml(os.path.join(ROOT, "scenarios", "right_angle.toml"))
    before = s.to_toml()
    with pytest.raises(flexbeam.ScenarioError) as e:
        s.set("simulation.dt", -1e-3)
    assert e.value.key == "simulation.dt"
    with pytest.raises(flexbeam.ScenarioError) as e:
        s.set("beam[7].length", 1.0)
    assert e.value.key == "beam[7].length"
    assert s.to_toml() == before
    s.set("beam[2].length", 1.5)
    assert s.to_dict()["beam"][1]["length"] == 1.5
    assert flexbeam.Scenario.from_dict(s.to_dict()).to_toml() == s.to_toml()
    assert flexbeam.Scenario.from_toml(s.to_toml()).dofs == s.dofs


def test_from_dict_builds_what_the_file_would():
    d = {
        "name": "from_dict",
        "beam": [{"length": 10.0, "angle_deg": 0.0, "elements": 10}],
        "motion": {"profile": "spin-up", "omega_s": np.float64(4.0), "t_s": 15.0},
        "simulation": {"t_end": 5.0, "dt": 1e-2, "models": ["full"]},
    }
    a = flexbeam.Scenario.from_dict(d).run()
    b = flexbeam.Scenario.from_toml(flexbeam.Scenario.from_dict(d).to_toml()).run()
    assert np.array_equal(a["full"]["beam1_end_v"], b["full"]["beam1_end_v"])
    with pytest.raises(ValueError, match="beam\\[1\\].length"):
        flexbeam.Scenario.from_dict({**d, "beam": [{"length": object(), "angle_deg": 0.0}]})


def test_matrices_are_those_flexbeam_export_writes(tmp_path):
    path = os.path.join("scenarios", "right_angle.toml")
    cli("export", path, "--out", str(tmp_path), "-q")
    exported = json.loads((tmp_path / "right_angle" / "matrices.json").read_text())
    m = flexbeam.Scenario.from_toml(os.path.join(ROOT, path)).matrices()
    for key in ("mass", "stiffness", "gyroscopic"):
        e = exported[key]
        dense = np.zeros((e["rows"], e["cols"]))
        dense[e["i"], e["j"]] = e["v"]
        assert np.array_equal(m[key].toarray(), dense), key
    assert m["dof_map"] == exported["dof_map"]


def test_modes_are_the_command_lines(tmp_path):
    path = os.path.join("scenarios", "right_angle.toml")
    done = cli("modes", path, "--sweep", "0:6:2", "--count", "4", "--out", str(tmp_path), "--json")
    ours = flexbeam.Scenario.from_toml(os.path.join(ROOT, path)).modes([0.0, 2.0, 4.0, 6.0], count=4)
    assert ours == json.loads(done.stdout)


SWEEP_BASE = """name = "panel_sweep"
[[beam]]
length = 8.0
angle_deg = 0.0
elements = 6
[motion]
profile = "spin-up"
omega_s = 2.0
t_s = 1.0
[simulation]
t_end = 1.5
dt = 1.0e-2
models = ["reduced"]
modes = 2
"""


def test_a_sweep_from_python_threads_is_flexbeam_sweep(tmp_path):
    """1000 points (40 spin rates x 25 lengths) run by two Python threads, against `flexbeam sweep`."""
    base_file = tmp_path / "panel_sweep.toml"
    base_file.write_text(SWEEP_BASE)
    cli("sweep", str(base_file), "--set", "motion.omega_s=0.25:10:0.25", "--set", "beam[1].length=4:16:0.5",
        "--jobs", "2", "--out", str(tmp_path), "-q")
    header, rows = read_csv(tmp_path / "panel_sweep" / "sweep.csv")
    assert len(rows) == 1000
    base = flexbeam.Scenario.from_toml(str(base_file))
    col = {name: j for j, name in enumerate(header)}

    def point(row):
        s = base.copy().set({"motion.omega_s": float(row[col["motion.omega_s"]])})
        s.set("beam[1].length", float(row[col["beam[1].length"]]))
        v = s.run()["reduced"]["beam1_end_v"]
        late = v[len(v) - math.ceil(len(v) / 6):]
        return [ten_digits(v.min()), ten_digits(v.max()), ten_digits(late.sum() / len(late))]

    with ThreadPoolExecutor(2) as pool:
        ours = list(pool.map(point, rows))
    for row, mine in zip(rows, ours):
        theirs = [float(row[col[f"beam1_end_{k}"]]) for k in ("v_min", "v_max", "v_late_mean")]
        assert row[col["status"]] == "ok"
        assert mine == theirs, row


def test_two_threads_run_two_scenarios_at_once():
    """Each run's progress reports fall between the other's first and last: the runs overlap,
    which they could not if a run held the GIL."""
    s = flexbeam.Scenario.from_toml(os.path.join(ROOT, "scenarios", "straight_10m.toml"))
    s.set("simulation.models", ["nonlinear"]).set("beam[1].elements", 8).set("simulation.t_end", 6.0)
    events = []
    lock = threading.Lock()

    def run(tag):
        def progress(model, step, steps):
            with lock:
                events.append(tag)

        return s.copy().run(progress=progress)

    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(run, ["a", "b"]))
    assert np.array_equal(results[0]["nonlinear"]["beam1_end_v"], results[1]["nonlinear"]["beam1_end_v"])
    first = {tag: events.index(tag) for tag in "ab"}
    last = {tag: len(events) - 1 - events[::-1].index(tag) for tag in "ab"}
    assert first["a"] < last["b"] and first["b"] < last["a"], "".join(events)
    # Interleaved, not one after the other.
    changes = sum(1 for x, y in zip(events, events[1:]) if x != y)
    assert changes >= 10, "".join(events)


def test_a_failing_progress_callback_stops_the_run_with_its_error():
    s = flexbeam.Scenario.from_toml(os.path.join(ROOT, "scenarios", "right_angle.toml"))

    def progress(model, step, steps):
        raise KeyError("stop here")

    with pytest.raises(KeyError, match="stop here"):
        s.run(progress=progress)


def test_result_columns_and_pandas_style_access():
    r = flexbeam.Scenario.from_toml(os.path.join(ROOT, "scenarios", "right_angle.toml")).run(models=["reduced"])
    assert r.models == ["reduced"]
    m = r["reduced"]
    assert m.columns[0] == "t" and "beam1_root_M" in m.columns
    assert m["beam1_end_v"].flags["C_CONTIGUOUS"] and not m["beam1_end_v"].flags["OWNDATA"]
    assert m.to_numpy().shape == (len(r.t), len(m.columns))
    with pytest.raises(KeyError, match="not a column"):
        m["beam9_end_v"]
    with pytest.raises(KeyError, match="it ran: reduced"):
        r["full"]


def test_mesh_convergence_is_compare_elements(tmp_path):
    path = os.path.join("scenarios", "straight_10m.toml")
    cli("compare", "elements", path, "--elements", "5,10,20", "--out", str(tmp_path), "-q")
    header, rows = read_csv(tmp_path / "straight_10m" / "elements.csv")
    ours = flexbeam.compare.elements(flexbeam.Scenario.from_toml(path), [5, 10, 20])
    col = {name: j for j, name in enumerate(header)}
    for i, row in enumerate(rows):
        assert int(row[col["dofs"]]) == ours["dofs"][i]
        assert float(row[col["max_abs_diff_to_finest_m"]]) == ten_digits(ours["diff_to_finest_m"]["beam1_end"][i])
        order = row[col["observed_order"]]
        assert (order == "" and math.isnan(ours["observed_order"]["beam1_end"][i])) or float(order) == ten_digits(
            ours["observed_order"]["beam1_end"][i]
        )
    # The cubic element converges at fourth order in the deflection (docs/validation.md).
    assert 3.5 < ours["observed_order"]["beam1_end"][0] < 4.5


def test_plan_is_flexbeam_plan():
    path = os.path.join("scenarios", "auto", "right_angle_auto.toml")
    theirs = json.loads(cli("plan", path, "--json").stdout)
    s = flexbeam.Scenario.from_toml(path)
    assert s.is_auto
    assert without_timings(s.plan()) == without_timings(theirs)
    with pytest.raises(ValueError, match="nothing to plan"):
        flexbeam.Scenario.from_toml(os.path.join("scenarios", "right_angle.toml")).plan()


def test_run_with_keys_set_is_the_changed_scenarios_run_and_changes_nothing():
    s = flexbeam.Scenario.from_toml(os.path.join("scenarios", "right_angle.toml"))
    before = s.to_toml()
    a = s.run(models=["reduced"], set={"beam[2].length": 1.5, "motion.omega_s": 4.0})
    b = s.copy().set({"beam[2].length": 1.5, "motion.omega_s": 4.0, "simulation.models": ["reduced"]}).run()
    assert np.array_equal(a["reduced"].to_numpy(), b["reduced"].to_numpy())
    assert s.to_toml() == before
    with pytest.raises(flexbeam.ScenarioError) as e:
        s.run(set={"simulation.dt": 0.0})
    assert e.value.key == "simulation.dt"


def test_accuracy_is_compare_accuracy(tmp_path):
    """The errors of every rung against the nonlinear reference, as accuracy.csv gives them."""
    text = open(os.path.join(ROOT, "scenarios", "straight_10m.toml")).read()
    text = text.replace("t_end = 30.0", "t_end = 4.0").replace("elements = 20", "elements = 8")
    path = tmp_path / "short_spin.toml"
    path.write_text(text)
    cli("compare", "accuracy", str(path), "--max-modes", "2", "--out", str(tmp_path), "-q")
    header, rows = read_csv(tmp_path / "straight_10m" / "accuracy.csv")
    ours = flexbeam.compare.accuracy(flexbeam.Scenario.from_toml(str(path)), max_modes=2)
    col = {name: j for j, name in enumerate(header)}
    everything = [ours["reference"]] + ours["rows"]
    assert [r[col["label"]] for r in rows] == [r["label"] for r in everything]
    for row, mine in zip(rows, everything):
        if mine["max_error_m"] is not None:
            assert float(row[col["max_abs_error_m"]]) == ten_digits(mine["max_error_m"]), mine["label"]
    # The reference resolves every rung: its error below a tenth of the smallest, or 1e-7 of the peak.
    smallest = min(r["max_error_m"] for r in ours["rows"] if r["max_error_m"])
    assert ours["reference_error_m"] < max(0.1 * smallest, 1e-7 * ours["peak_m"])


def test_stiffening_is_compare_stiffening(tmp_path):
    """The unstiffened model runs away above its critical speed (3.80 rad/s, below the 6 rad/s
    the beam is spun to); the stiffened one does not. The numbers of stiffening.csv."""
    path = os.path.join("scenarios", "straight_10m.toml")
    cli("compare", "stiffening", path, "--out", str(tmp_path), "-q")
    header, rows = read_csv(tmp_path / "straight_10m" / "stiffening.csv")
    col = {name: j for j, name in enumerate(header)}
    ours = flexbeam.compare.stiffening(flexbeam.Scenario.from_toml(path))
    for row in rows[:2]:  # the third row is the static K alone
        mine = ours[row[col["variant"]]]
        assert mine.status.split(" ")[0] == row[col["status"]]
        assert float(row[col["v_min_m"]]) == ten_digits(mine["beam1_end_v"].min())
    assert ten_digits(ours["critical_speed_unstiffened"]) == float(rows[1][col["critical_speed_rad_s"]])
    assert ours["stiffened"].status == "ok" and ours["unstiffened"].status.startswith("diverged")


def test_to_pandas_indexes_by_time():
    pd = pytest.importorskip("pandas")
    r = flexbeam.Scenario.from_toml(os.path.join("scenarios", "right_angle.toml")).run(models=["reduced"])
    frame = r.to_pandas()
    assert isinstance(frame, pd.DataFrame) and frame.index.name == "t"
    assert np.array_equal(frame[("reduced", "beam1_end_v")].to_numpy(), r["reduced"]["beam1_end_v"])


TORQUE_HUB = """name = "torque_hub"
[[beam]]
length = 10.0
angle_deg = 0.0
elements = 10
[hub]
inertia = 50.0
[motion]
profile = "torque"
torque_steps = [[0.0, 100.0], [2.0, -100.0], [4.0, 0.0]]
[simulation]
t_end = 20.0
dt = 1.0e-2
models = ["full"]
"""


def test_linearize_is_flexbeam_linearize_and_its_matrix_market_files_read_back(tmp_path):
    """The plant's matrices as Python returns them, as linear.json holds them, and as scipy
    reads the Matrix Market files (to the 17 digits they are written with)."""
    scipy_io = pytest.importorskip("scipy.io")
    path = tmp_path / "torque_hub.toml"
    path.write_text(TORQUE_HUB)
    cli("linearize", str(path), "--modes", "4", "--out", str(tmp_path), "-q")
    folder = tmp_path / "torque_hub"
    saved = json.loads((folder / "linear.json").read_text())
    ours = flexbeam.Scenario.from_toml(str(path)).linearize(modes=4)
    for name in "ABCD":
        assert np.array_equal(ours[name], np.array(saved[name])), name
        assert np.array_equal(scipy_io.mmread(str(folder / f"{name}.mtx")), ours[name]), name
    assert ours["outputs"] == saved["outputs"] == ["hub_theta", "hub_omega", "beam1_end_v", "beam1_end_u"]
    # The coupled frequencies at 10 elements: the first within 1e-4 of the exact 10.1005 rad/s.
    w = np.sort(np.linalg.eigvals(ours["A"]).imag)
    assert abs(w[w > 1e-3][0] / 10.1005 - 1) < 1e-4
    with pytest.raises(flexbeam.SimulationError, match="hub with inertia"):
        flexbeam.Scenario.from_toml(os.path.join("scenarios", "right_angle.toml")).linearize()
    # modes="auto" is `--modes auto`: the same choice, the same matrices.
    auto = flexbeam.Scenario.from_toml(str(path)).linearize(modes="auto", tolerance=1e-2)
    cli("linearize", str(path), "--modes", "auto", "--tolerance", "1e-2", "--out", str(tmp_path), "-q")
    saved = json.loads((folder / "linear.json").read_text())
    assert np.array_equal(auto["A"], np.array(saved["A"])) and auto["modes_auto"]["modes"] == saved["modes_auto"]["modes"]
    assert auto["modes_auto"]["error"] <= 1e-2
    with pytest.raises(ValueError, match="auto"):
        flexbeam.Scenario.from_toml(str(path)).linearize(modes="six")
    # The arguments are checked as the command line checks them.
    for kwargs, says in [
        (dict(modes="auto", tolerance=0.0), "tolerance: must be a positive number"),
        (dict(modes="auto", tolerance=-1e-3), "tolerance: must be a positive number"),
        (dict(modes=3, tolerance=1e-2), "tolerance: only with modes auto"),
        (dict(omega=float("nan")), "omega: must be a finite number"),
    ]:
        with pytest.raises(ValueError, match=says):
            flexbeam.Scenario.from_toml(str(path)).linearize(**kwargs)


def test_linearize_about_a_spin_is_the_command_line_s_and_stiffer(tmp_path):
    """`linearize(omega=W)` is `flexbeam linearize --omega W`: the plant about the steady spin.
    Spinning at 2 rad/s stiffens the 10 m beam on its free hub: its first coupled frequency rises
    above the 10.1 rad/s at rest, and the plant is still undamped (every eigenvalue on the
    imaginary axis, to round-off). `modes=3` gives it on the hub's rotation and three modes."""
    path = tmp_path / "torque_hub.toml"
    path.write_text(TORQUE_HUB)
    cli("linearize", str(path), "--omega", "2", "--out", str(tmp_path), "-q")
    saved = json.loads((tmp_path / "torque_hub" / "linear.json").read_text())
    spinning = flexbeam.Scenario.from_toml(str(path)).linearize(omega=2.0)
    assert np.array_equal(spinning["A"], np.array(saved["A"])) and saved["omega_rad_s"] == 2.0
    first = lambda plant: np.sort(np.abs(np.linalg.eigvals(plant["A"]).imag))
    at_rest, spun = first(flexbeam.Scenario.from_toml(str(path)).linearize()), first(spinning)
    assert spun[spun > 1e-3][0] > at_rest[at_rest > 1e-3][0] * 1.01
    assert np.abs(np.linalg.eigvals(spinning["A"]).real).max() < 1e-6 * np.abs(np.linalg.eigvals(spinning["A"])).max()
    # On the rotation and 3 modes of the spinning beam, as `--modes 3`: its first coupled
    # frequency 1.1e-6 above the full plant's (measured; the truncated modes stiffen it a little).
    modal = flexbeam.Scenario.from_toml(str(path)).linearize(modes=3, omega=2.0)
    cli("linearize", str(path), "--omega", "2", "--modes", "3", "--out", str(tmp_path), "-q")
    saved = json.loads((tmp_path / "torque_hub" / "linear.json").read_text())
    assert np.array_equal(modal["A"], np.array(saved["A"])) and modal["states"][:2] == ["rigid", "mode1"]
    low = first(modal)
    assert modal["A"].shape == (8, 8) and abs(low[low > 1e-3][0] / spun[spun > 1e-3][0] - 1) < 1e-5


def test_full_vs_reduced_is_the_table2_row(tmp_path):
    path = os.path.join("scenarios", "right_angle.toml")
    cli("compare", "full-vs-reduced", path, "--out", str(tmp_path), "-q")
    header, rows = read_csv(tmp_path / "table2.csv")
    col = {name: j for j, name in enumerate(header)}
    ours = flexbeam.compare.full_vs_reduced(flexbeam.Scenario.from_toml(path))
    row = rows[0]
    assert row[col["scenario"]] == ours["scenario"] and int(row[col["full_dofs"]]) == ours["full_dofs"]
    assert float(row[col["max_abs_diff_m"]]) == ten_digits(ours["max_abs_diff_m"])
    assert ours["reduced_modes"] == int(row[col["reduced_modes"]]) == 3
