"""The edges: one error hierarchy, one command-line boundary (one line, exit 2, never a
traceback), hostile numbers, nesting and text, and the semantics that used to be quietly
wrong (overridden empty mass, profiles loaded by path, speeds that are not levels)."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import uavplan
from tests.helpers import EXAMPLES, CliRun, hide_package, local_problem, run_cli
from uavplan import errors
from uavplan.cli import main
from uavplan.errors import (
    MissingDependencyError,
    OptionError,
    OutputError,
    PlanError,
    ProblemError,
    SolverError,
    UavplanError,
)
from uavplan.jsonio import dumps_json
from uavplan.problem import problem_from_dict

FIVE = EXAMPLES / "five_stops_local.json"


def five_doc() -> dict[str, Any]:
    doc: dict[str, Any] = json.loads(FIVE.read_text())
    return doc


def write(tmp_path: Path, doc: Any, name: str = "p.json") -> Path:
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return path


def one_error_line(run: pytest.CaptureFixture[str] | CliRun) -> str:
    """The one line on standard error (asserting there is exactly one, and no traceback)."""
    err = run.err if isinstance(run, CliRun) else run.readouterr().err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    return lines[0]


# -- one error hierarchy -------------------------------------------------------------------


def test_every_error_of_ours_derives_from_one_base_and_keeps_its_old_import() -> None:
    from uavplan import bench, formats, power
    from uavplan.power import fit, profiles
    from uavplan.solvers import base

    classes = [getattr(errors, n) for n in errors.__all__ if n not in ("UavplanError", "require")]
    assert len(classes) == 10
    assert all(issubclass(c, UavplanError) for c in classes)
    # the old homes still work and name the same classes
    assert uavplan.problem.ProblemError is errors.ProblemError is uavplan.ProblemError
    assert profiles.ProfileError is power.ProfileError is errors.ProfileError
    assert fit.FitError is errors.FitError
    assert formats.FormatError is errors.FormatError
    assert bench.BenchError is errors.BenchError
    assert base.SolverError is uavplan.solvers.SolverError is errors.SolverError
    # input errors are still ValueErrors, run-time ones RuntimeErrors
    assert issubclass(errors.ProblemError, ValueError) and issubclass(PlanError, ValueError)
    assert issubclass(SolverError, RuntimeError) and issubclass(errors.BenchError, RuntimeError)


@pytest.mark.parametrize(
    ("module", "extra"), [("pyvrp", "bench"), ("matplotlib.pyplot", "plot"), ("pyulog", "fit")]
)
def test_one_require_names_the_pip_extra(
    module: str, extra: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, module, None)  # importing it now fails
    with pytest.raises(MissingDependencyError) as info:
        errors.require(module, extra)
    top = module.split(".", maxsplit=1)[0]
    assert str(info.value) == (
        f"{top} is not installed; install it with: python3 -m pip install 'uavplan[{extra}]'"
    )
    assert isinstance(info.value, ImportError)


def test_power_show_png_without_matplotlib_names_the_extra(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    hide_package(monkeypatch, "matplotlib")
    capsys.readouterr()
    out = tmp_path / "c.png"
    res = run_cli("power", "show", "quad-1kg", "--png", str(out))
    assert res.code == 2
    err = res.err
    assert err.count("\n") == 1 and "uavplan[plot]" in err and not out.exists()


# -- one command-line boundary -------------------------------------------------------------


def test_solver_error_is_one_line_and_exit_2(monkeypatch: pytest.MonkeyPatch) -> None:
    from uavplan import cli

    def broken(*_a: Any, **_k: Any) -> Any:
        raise SolverError("exact: returned an infeasible plan (energy over budget)")

    monkeypatch.setattr(cli, "solve_judged", broken)
    res = run_cli("plan", str(FIVE), "--method", "greedy")
    assert res.code == 2
    assert one_error_line(res) == "error: exact: returned an infeasible plan (energy over budget)"


def test_an_error_that_is_not_ours_is_a_bug_and_propagates(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from uavplan import cli

    def broken(*_a: Any, **_k: Any) -> Any:
        raise ValueError("a bug")

    monkeypatch.setattr(cli, "solve_judged", broken)
    with pytest.raises(ValueError, match="a bug"):
        main(["plan", str(FIVE), "--method", "greedy"])


def test_error_lines_never_break_or_fail_to_print(capsys: pytest.CaptureFixture[str]) -> None:
    from uavplan.cli import _error_line

    _error_line("field: two\nlines and a lone surrogate \udc80")
    line = one_error_line(capsys)
    assert line == "error: field: two lines and a lone surrogate \\udc80"


# -- never a traceback: numbers, nesting, text ---------------------------------------------

HUGE = int("9" * 400)


@pytest.mark.parametrize(
    ("path", "field"),
    [
        (("waypoints", 0, "deadline_s"), "waypoints[0].deadline_s"),
        (("waypoints", 1, "payload_kg"), "waypoints[1].payload_kg"),
        (("waypoints", 2, "x_m"), "waypoints[2].x_m"),
        (("waypoints", 0, "service_s"), "waypoints[0].service_s"),
        (("depot", "y_m"), "depot.y_m"),
        (("drone", "battery_mah"), "drone.battery_mah"),
        (("drone", "empty_mass_kg"), "drone.empty_mass_kg"),
        (("drone", "v_max_ms"), "drone.v_max_ms"),
    ],
)
def test_a_400_digit_integer_anywhere_is_one_line_naming_the_field(
    path: tuple[Any, ...], field: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    doc = five_doc()
    if path[-1] == "battery_mah":
        doc["drone"]["nominal_voltage_v"] = 11.1
    node: Any = doc
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = HUGE
    f = write(tmp_path, doc)
    for args in (["plan", str(f), "--method", "greedy"], ["evaluate", str(f), "--order", "A"]):
        assert main([*args, "--speeds", "5"] if args[0] == "evaluate" else args) == 2
        line = one_error_line(capsys)
        assert line.startswith(f"error: {field}: a 400-digit integer is out of range")


def test_huge_and_non_finite_numbers_in_a_plan_file_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = tmp_path / "plan.json"
    assert main(["plan", str(FIVE), "--method", "greedy", "-o", str(plan)]) == 0
    capsys.readouterr()
    doc = json.loads(plan.read_text())
    doc["legs"][0]["speed_ms"] = HUGE
    edited = write(tmp_path, doc, "edited.json")
    res = run_cli("export", str(edited), "--problem", str(FIVE), "-f", "wpl")
    assert res.code == 2
    assert "speed_ms: must all be finite numbers" in one_error_line(res)
    doc = json.loads(plan.read_text())
    doc["energy_wh"] = HUGE
    edited = write(tmp_path, doc, "edited2.json")
    res = run_cli("export", str(edited), "--problem", str(FIVE), "-f", "wpl")
    assert res.code == 2
    assert "energy_wh: must be a finite number" in one_error_line(res)


DEEP = "[" * 100_000 + "]" * 100_000


@pytest.mark.parametrize(
    "text",
    [
        DEEP,
        '{"name": "x", "depot": {"x_m": 0, "y_m": 0}, "waypoints": ' + DEEP + ', "drone": "q"}',
        '{"name": ' + "[" * 200 + "]" * 200 + "}",  # parses, but deeper than we accept
    ],
)
def test_deeply_nested_json_is_one_line_in_every_reader(
    text: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = write(tmp_path, text, "deep.json")
    plan_f = write(tmp_path, text, "deep.plan")
    commands = [
        ["plan", str(f)],
        ["evaluate", str(f), "--order", "A", "--speeds", "5"],
        ["export", str(f), "--problem", str(FIVE)],
        ["import-plan", str(plan_f), "--requests", str(f)],
        ["power", "show", str(f)],
    ]
    for args in commands:
        assert main(args) == 2, args
        assert "nested too deeply" in one_error_line(capsys), args


def test_seed_and_iterations_out_of_range_are_refused_at_every_boundary(tmp_path: Path) -> None:
    big = "99999999999999999999999"
    for option in ("--seed", "--iterations"):
        for value in (big, "-1"):
            res = run_cli("plan", str(FIVE), "--method", "anneal", option, value)
            assert res.code == 2
            assert one_error_line(res).startswith(f"error: {option}: must be an integer")
    res = run_cli("bench", "run", "--suite", str(tmp_path), "--seed", big)
    assert res.code == 2
    assert one_error_line(res).startswith("error: --seed: must be an integer")
    p = uavplan.load_problem(FIVE)
    with pytest.raises(OptionError, match="seed: must be an integer"):
        uavplan.solve(p, "anneal", seed=int(big))
    with pytest.raises(OptionError, match="iterations: must be an integer"):
        uavplan.solve(p, "auto", iterations=int(big))
    with pytest.raises(OptionError, match="iterations: must be an integer"):
        uavplan.solve(p, "anneal", iterations=2.5)


@pytest.mark.parametrize("field", ["id", "app"])
def test_a_lone_surrogate_is_refused_at_load_naming_the_field(field: str, tmp_path: Path) -> None:
    doc = five_doc()
    doc["waypoints"][1][field] = "B\ud800"
    f = write(tmp_path, doc)
    res = run_cli("plan", str(f), "--method", "greedy")
    assert res.code == 2
    line = one_error_line(res)
    assert line.startswith(f"error: waypoints[1].{field}: ") and "lone surrogate" in line
    with pytest.raises(ProblemError, match="surrogate"):
        problem_from_dict(doc)


@pytest.mark.parametrize(
    ("where", "value", "message"),
    [
        ("x_m", 1e200, "waypoints[0].x_m: 1e+200 is out of range"),
        ("x_m", 2e7, "waypoints[0].x_m: must be within ±1e+07 m, got 2e+07"),
        ("y_m", -1.5e7, "waypoints[0].y_m: must be within ±1e+07 m, got -1.5e+07"),
    ],
)
def test_coordinates_are_bounded(where: str, value: float, message: str, tmp_path: Path) -> None:
    doc = five_doc()
    doc["waypoints"][0][where] = value
    f = write(tmp_path, doc)
    res = run_cli("evaluate", str(f), "--order", "A", "--speeds", "5", "--json")
    assert res.code == 2
    assert message in one_error_line(res)


def test_coordinates_built_in_code_are_bounded_too() -> None:
    p = uavplan.load_problem(FIVE)
    far = p.waypoints[0].__class__(**{**vars(p.waypoints[0]), "x_m": 1e200})
    with pytest.raises(ProblemError, match=r"waypoints\[0\]\.x_m"):
        p.replace(waypoints=(far, *p.waypoints[1:]))


@pytest.mark.parametrize(("lat", "lon"), [(90.5, 0.1), (0.1, -180.5)])
def test_latitude_and_longitude_are_in_range(lat: float, lon: float, tmp_path: Path) -> None:
    doc = json.loads((EXAMPLES / "campus_deliveries.json").read_text())
    doc["waypoints"][0].update(lat=lat, lon=lon)
    res = run_cli("plan", str(write(tmp_path, doc)), "--method", "greedy")
    assert res.code == 2
    line = one_error_line(res)
    assert "waypoints[0].lat" in line if lat > 90 else "waypoints[0].lon" in line


def test_json_we_write_is_strict_json(tmp_path: Path) -> None:
    def strict(text: str) -> Any:
        def refuse(name: str) -> None:
            raise AssertionError(f"{name} in output")

        return json.loads(text, parse_constant=refuse)

    # absurd and non-finite speeds are violations, and every figure stays finite
    for speeds in ("1e300", "inf", "nan", "-5"):
        res = run_cli("evaluate", str(FIVE), "--order", "C,A", "--speeds", speeds, "--json")
        assert res.code == 0
        doc = strict(res.out)
        assert not doc["feasible"] and doc["violations"]
    with pytest.raises(OutputError, match=r"legs\[1\]\.energy_wh: is not a finite number"):
        dumps_json({"legs": [{"energy_wh": 1.0}, {"energy_wh": float("inf")}]})
    assert dumps_json({"a": [1.5, 2]}) == json.dumps({"a": [1.5, 2]}, indent=2)


@pytest.mark.parametrize("step", [1e-8, 1e-9, 1e-300])
def test_a_tiny_speed_step_is_refused_before_any_array_is_built(
    step: float, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    doc = five_doc()
    doc["drone"]["speed_step_ms"] = step
    t0 = time.perf_counter()
    assert main(["plan", str(write(tmp_path, doc)), "--method", "greedy"]) == 2
    assert time.perf_counter() - t0 < 5.0  # nothing is allocated: not a timing of the product
    assert one_error_line(capsys) == (
        "error: drone.speed_step_ms: more than 64 speed levels; use a coarser step"
    )


def test_a_range_of_simulated_speeds_is_counted_before_it_is_built(tmp_path: Path) -> None:
    out = tmp_path / "t.csv"
    res = run_cli("power", "simulate", "--speeds", "0:1e9:1e-9", "-o", str(out))
    assert res.code == 2
    assert "more than 10000 values" in one_error_line(res)
    res = run_cli("power", "simulate", "--speeds", "0:inf:1", "-o", str(out))
    assert res.code == 2
    assert "--speeds: expected numbers" in one_error_line(res)
    assert not out.exists()


# -- semantics that were quietly wrong ------------------------------------------------------


def test_overridden_empty_mass_reaches_the_parcel_drag() -> None:
    from uavplan.power import physics

    wp = [{"id": "a", "x_m": 500, "y_m": 0, "payload_kg": 0.0, "deadline_s": 900, "app": "x"}]
    for empty in (0.7, 1.0, 1.3):
        p = local_problem(wp, empty_mass_kg=empty, max_takeoff_mass_kg=2.5)
        params = dict(
            zip(physics.PARAM_NAMES, p.drone.power.params.tolist(), strict=True),
            empty_mass_kg=empty,
        )
        no_parcel_drag = uavplan.power.physics_model({**params, "parcel_drag_coefficient": 0.0})
        # nothing on board: no parcel drag at all, whatever the empty mass
        assert float(p.drone.power.power_w(empty, 8.0)) == float(no_parcel_drag.power_w(empty, 8.0))
        # 0.2 kg on board: the drag of a 0.2 kg parcel, measured from this empty mass
        assert float(p.drone.power.power_w(empty + 0.2, 8.0)) > float(
            no_parcel_drag.power_w(empty + 0.2, 8.0)
        )
    shipped = local_problem(wp)
    own = uavplan.power.load_profile("quad-1kg").power.params
    assert shipped.drone.power.params.tobytes() == own.tobytes()  # untouched, bit for bit


def test_a_profile_loaded_by_path_is_named_by_its_path(tmp_path: Path) -> None:
    prof = json.loads(
        (Path(uavplan.__file__).parent / "power" / "profiles" / "quad-1kg.json").read_text()
    )
    prof["power_model"]["params"]["avionics_power_w"]["value"] = 60.0
    path = tmp_path / "quad-heavy-avionics.json"
    path.write_text(json.dumps(prof))
    doc = five_doc()
    doc["drone"]["profile"] = str(path)
    p = problem_from_dict(doc)
    plan = uavplan.solve(p, "greedy")
    assert plan.to_dict()["drone"]["profile"] == str(path)
    assert p.to_dict()["drone"]["profile"] == str(path)
    again = problem_from_dict(p.to_dict())
    replay = uavplan.evaluate(again, list(plan.order), list(plan.speeds_ms))
    assert replay.energy_wh == plan.energy_wh  # the very model that judged it
    shipped = uavplan.evaluate(
        problem_from_dict(five_doc()), list(plan.order), list(plan.speeds_ms)
    )
    assert shipped.energy_wh < plan.energy_wh  # the shipped model is another one


def test_a_speed_that_is_not_a_level_is_a_violation_and_cannot_be_exported(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    res = run_cli("evaluate", str(FIVE), "--order", "C,A", "--speeds", "7.3", "--json")
    assert res.code == 0
    doc = res.json()
    assert not doc["feasible"]
    assert "leg depot->C: speed 7.3 m/s is not one of the speed levels" in doc["violations"][0]
    res = run_cli("evaluate", str(FIVE), "--order", "C,A", "--speeds", "7.5", "--json")
    assert res.code == 0
    assert json.loads(res.out)["feasible"]
    plan = tmp_path / "plan.json"
    assert main(["plan", str(FIVE), "--method", "greedy", "-o", str(plan)]) == 0
    capsys.readouterr()
    edited = json.loads(plan.read_text())
    edited["legs"][0]["speed_ms"] = 7.3
    edited.pop("energy_wh")
    f = write(tmp_path, edited, "edited.json")
    out = tmp_path / "m.plan"
    origin = ["--origin", "52.2,0.12"]
    res = run_cli("export", str(f), "--problem", str(FIVE), *origin, "-o", str(out))
    assert res.code == 2
    line = one_error_line(res)
    assert "infeasible" in line and "not one of the speed levels" in line
    assert not out.exists()


def test_auto_refuses_unknown_options_like_every_method() -> None:
    p = uavplan.load_problem(FIVE)
    for method in uavplan.METHODS:
        with pytest.raises(OptionError, match="unknown option 'colour'"):
            uavplan.solve(p, method, colour="red")


@pytest.mark.parametrize("limit", [float("nan"), -1.0, 0.0, float("inf"), True])
def test_a_time_limit_must_be_a_positive_finite_number(limit: float) -> None:
    p = uavplan.load_problem(FIVE)
    with pytest.raises(OptionError, match="time_limit_s: must be a positive number"):
        uavplan.solve(p, "greedy", time_limit_s=limit)


@pytest.mark.parametrize("index", [1.7, 1.0, True, False, np.bool_(True), None])
def test_evaluate_refuses_indices_that_are_not_integers(index: Any) -> None:
    p = uavplan.load_problem(FIVE)
    with pytest.raises(PlanError, match=r"order\[1\]: must be a waypoint id or an integer"):
        uavplan.evaluate(p, [0, index], [5.0, 5.0, 5.0])
    assert uavplan.evaluate(p, [0, np.int64(1)], [5.0, 5.0, 5.0]).order == ("A", "B")


@pytest.mark.parametrize(
    ("wid", "message"),
    [
        ("a,b", "waypoints[0].id: 'a,b' holds a comma"),
        ("", "waypoints[0].id: must be a non-empty string, got ''"),
        ("  \t", "waypoints[0].id: must be a non-empty string"),
        (" A", "waypoints[0].id: ' A' begins or ends with whitespace"),
    ],
)
def test_ids_that_order_cannot_name_are_refused_at_load(
    wid: str, message: str, tmp_path: Path
) -> None:
    doc = five_doc()
    doc["waypoints"][0]["id"] = wid
    res = run_cli("plan", str(write(tmp_path, doc)), "--method", "greedy")
    assert res.code == 2
    assert message in one_error_line(res)


# -- the other readers ----------------------------------------------------------------------


def test_a_malformed_results_file_is_one_line(tmp_path: Path) -> None:
    folder = tmp_path / "r"
    folder.mkdir()
    row = {"instance": "n05/M_A1", "method": "greedy", "order": ["a"], "speeds_ms": [5.0, 5.0]}
    (folder / "results.json").write_text(json.dumps({"results": [row]}))
    res = run_cli("bench", "check", str(folder))
    assert res.code == 2
    assert "results[0].feasible: missing or of the wrong type" in one_error_line(res)
    (folder / "results.json").write_text('{"results": [1e999]}')
    res = run_cli("bench", "report", str(folder))
    assert res.code == 2
    assert "results[0]: must be an object" in one_error_line(res)


def test_profile_names_that_no_file_can_have_are_one_line(tmp_path: Path) -> None:
    for name in ("x" * 5000 + ".json", "../profiles/quad-1kg", "a\x00b.json"):
        doc = five_doc()
        doc["drone"]["profile"] = name
        res = run_cli("plan", str(write(tmp_path, doc)), "--method", "greedy")
        assert res.code == 2
        assert "drone.profile: unknown profile" in one_error_line(res)


def test_mission_and_vehicle_numbers_are_checked(tmp_path: Path) -> None:
    args = ["export", str(FIVE), "--origin", "52.2,0.12", "-f", "qgc"]
    res = run_cli(*args, "--home-alt", "nan")
    assert res.code == 2
    assert one_error_line(res).startswith("error: --home-alt: must be in")
    vehicle = write(tmp_path, {"empty_mass_kg": HUGE, "battery_wh": 50}, "vehicle.json")
    log = tmp_path / "a.csv"
    log.write_text("t\n")
    out = tmp_path / "p.json"
    res = run_cli("power", "fit-logs", str(log), "--vehicle", str(vehicle), "-o", str(out))
    assert res.code == 2
    assert "empty_mass_kg: must be finite" in one_error_line(res)
    assert not out.exists()


def quad_profile() -> dict[str, Any]:
    path = Path(uavplan.__file__).parent / "power" / "profiles" / "quad-1kg.json"
    doc: dict[str, Any] = json.loads(path.read_text())
    return doc


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("power_model", "params", "parcel_density_kgm3", "value"), "power_model.params"),
        (("empty_mass_kg", "value"), "empty_mass_kg must be in (0, 10000] kg, got 0"),
        (("v_min_ms", "value"), "v_min_ms must be in [0.01, 1000] m/s, got 0"),
    ],
)
def test_a_profile_no_drone_can_have_is_one_line(
    change: tuple[str, ...], message: str, tmp_path: Path
) -> None:
    prof = quad_profile()
    node: Any = prof
    for k in change[:-1]:
        node = node[k]
    node[change[-1]] = 0
    f = write(tmp_path, prof, "prof.json")
    res = run_cli("power", "show", str(f))
    assert res.code == 2
    assert message in one_error_line(res)


def test_odd_profile_metadata_and_huge_speed_caps_still_show(tmp_path: Path) -> None:
    prof = quad_profile()
    prof["power_model"]["params"]["v_cap_ms"]["value"] = 1e300
    prof["power_model"]["params"]["max_thrust_n"]["value"] = 1e200  # max speed ~1e100 m/s
    prof["calibration"] = [1, 2]
    f = write(tmp_path, prof, "prof.json")
    res = run_cli("power", "show", str(f), "--masses", "1.0")
    assert res.code == 0
    out = res.out
    assert "quad-1kg (physics)" in out
    prof["name"] = "quad\ud800"
    f = write(tmp_path, prof, "prof.json")
    res = run_cli("power", "show", str(f))
    assert res.code == 2
    assert "name must be a string of valid Unicode" in one_error_line(res)


def test_a_speed_so_slow_it_rounds_to_zero_is_refused(tmp_path: Path) -> None:
    doc = five_doc()
    doc["drone"]["v_min_ms"] = 5e-324
    res = run_cli("plan", str(write(tmp_path, doc)), "--method", "greedy")
    assert res.code == 2
    assert one_error_line(res).startswith("error: drone.v_min_ms: must be >= 0.01 m/s")


def test_a_qgc_item_of_the_wrong_shape_is_one_line(tmp_path: Path) -> None:
    data = Path(__file__).parent / "data"
    doc = json.loads((data / "qgroundcontrol_sample.plan").read_text())
    nav = next(i for i in doc["mission"]["items"] if i.get("command") == 16)
    nav["frame"] = [3]
    f = write(tmp_path, doc, "m.plan")
    csv = data / "qgroundcontrol_sample_requests.csv"
    res = run_cli("import-plan", str(f), "--requests", str(csv))
    assert res.code == 2
    assert "frame: NAV_WAYPOINT in frame [3]" in one_error_line(res)
    nav["frame"] = 3
    nav["params"][4] = HUGE
    f = write(tmp_path, doc, "m.plan")
    res = run_cli("import-plan", str(f), "--requests", str(csv))
    assert res.code == 2
    assert "latitude is 99999" in one_error_line(res)


def test_bench_generate_refuses_bad_seeds_and_unwritable_folders(tmp_path: Path) -> None:
    res = run_cli("bench", "generate", "--out", str(tmp_path / "g"), "--seed", "-5")
    assert res.code == 2
    assert one_error_line(res).startswith("error: --seed: must be an integer")
    blocker = tmp_path / "file"
    blocker.write_text("")
    res = run_cli("bench", "generate", "--out", str(blocker / "sub"))
    assert res.code == 2
    assert one_error_line(res).startswith(f"error: --out: cannot write into {blocker}")


def test_a_file_name_too_long_for_the_file_system_is_one_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    long = "a" * 5000 + ".json"
    for args in (
        ["plan", long],
        ["evaluate", long, "--order", "A", "--speeds", "5"],
        ["bench", "run", "--suite", long],
        [
            "power",
            "fit-logs",
            long[:-5] + ".csv",
            "--empty-mass-kg",
            "1",
            "--battery-wh",
            "5",
            "-o",
            "x.json",
        ],
    ):
        assert main(args) == 2, args[0]
        one_error_line(capsys)
