"""Planning under flight timing: --timing/--firmware/--min-hold, the repair of plans that do
not fit the budget in flight, and plan JSON that export judges again the same way."""

from __future__ import annotations

import contextlib
import io
import json
import tempfile
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavplan.cli import main
from uavplan.errors import OptionError
from uavplan.flight.planning import judge_repaired, overhead_bound_wh, solve_judged, with_timing
from uavplan.problem import Problem, load_problem, problem_from_dict
from uavplan.schedule import Plan, evaluate
from uavplan.solvers import solve

from .conftest import EXAMPLES

CAMPUS = EXAMPLES / "campus_deliveries.json"


def _doc(**changes: Any) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads(CAMPUS.read_text())
    doc.update(changes)
    return doc


def test_with_timing_overrides_and_refuses() -> None:
    p = load_problem(CAMPUS)
    assert p.timing == "cruise"
    f = with_timing(p, "flight", "px4", 3.0)
    assert f.timing == "flight" and f.flight is not None
    assert (f.flight.firmware, f.flight.min_hold_s) == ("px4", 3.0)
    assert with_timing(f, "cruise").timing == "cruise"
    again = with_timing(f, None, "ardupilot")
    assert again.flight is not None and again.flight.firmware == "ardupilot"
    assert again.flight.min_hold_s == 3.0
    with pytest.raises(OptionError, match="--firmware"):
        with_timing(p, "flight")
    with pytest.raises(OptionError, match="--min-hold"):
        with_timing(p, None, None, 3.0)
    with pytest.raises(OptionError, match="--timing"):
        with_timing(p, "warp")
    with pytest.raises(OptionError, match="--min-hold"):
        with_timing(p, "flight", "px4", -1.0)


def test_repair_makes_the_campus_plan_feasible_in_flight() -> None:
    """The cruise plan of the campus example breaks the budget once flown; repaired (as a
    baseline that knows only l / V is) it does not, and says how it was made."""
    p = with_timing(load_problem(CAMPUS), "flight", "ardupilot")
    cruise = solve(p.replace(timing="cruise"), "greedy", time_limit_s=1.0)
    flown = evaluate(p, cruise.order, cruise.speeds_ms)
    plan = judge_repaired(p, lambda q: solve(q, "greedy", time_limit_s=1.0))
    assert not flown.feasible  # the climb, S-curves, holds and landing break the budget
    assert plan.feasible and not plan.optimal
    assert plan.stats["repair"]["budget_reductions_wh"][0] > 0
    assert plan.stats["repair"]["attempts"] >= 1 and plan.stats["repair"]["total_wall_ms"] > 0
    assert plan.energy_wh <= p.energy_budget_wh
    assert plan.stats["optimised_under"] == "cruise"
    assert 0 < overhead_bound_wh(p) < p.energy_budget_wh
    direct = solve_judged(p, "greedy", time_limit_s=1.0)  # planned with the flight model
    assert direct.feasible and "optimised_under" not in direct.stats
    assert direct.energy_wh <= p.energy_budget_wh


@settings(max_examples=12, deadline=None)
@given(
    keep=st.lists(st.booleans(), min_size=8, max_size=8).filter(any),
    battery_wh=st.floats(min_value=12.0, max_value=60.0),
    firmware=st.sampled_from(["ardupilot", "px4"]),
    min_hold=st.sampled_from([0.0, 2.0, 7.5]),
    method=st.sampled_from(["greedy", "anneal", "exact", "auto"]),
)
def test_every_plan_of_plan_timing_flight_is_feasible_in_flight(
    keep: list[bool], battery_wh: float, firmware: str, min_hold: float, method: str
) -> None:
    """Whatever the budget, the autopilot and the least hold, the plan ``uavplan plan
    --timing flight`` prints is feasible under flight timing (at worst it visits nothing)."""
    doc = _doc()
    doc["waypoints"] = [w for w, k in zip(doc["waypoints"], keep, strict=True) if k]
    doc["drone"] = {"profile": "quad-1kg", "battery_wh": battery_wh}
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "p.json"
        path.write_text(json.dumps(doc))
        args = ["plan", str(path), "--timing", "flight", "--firmware", firmware]
        args += ["--min-hold", str(min_hold), "--method", method, "--time-limit", "0.5"]
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert main([*args, "--json"]) == 0
    got = json.loads(out.getvalue())
    assert got["timing"] == "flight" and got["flight"]["firmware"] == firmware
    assert got["flight"]["min_hold_s"] == min_hold
    # the solvers plan with the flight model: exact's proof holds under flight timing
    assert got["optimal"] == (method in ("exact", "auto") and got["stats"]["status"] == "optimal")
    p = with_timing(problem_from_dict(doc), "flight", firmware, min_hold)
    judged = evaluate(p, got["order"], [g["speed_ms"] for g in got["legs"]])  # once more
    assert judged.feasible and got["feasible"]
    assert judged.energy_wh == pytest.approx(got["energy_wh"], abs=1e-9)


def test_plan_min_hold_exports_without_repeating_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "plan.json"
    args = ["plan", str(CAMPUS), "--timing", "flight", "--firmware", "ardupilot"]
    assert main([*args, "--min-hold", "3", "-o", str(out), "--method", "greedy"]) == 0
    doc = json.loads(out.read_text())
    assert doc["timing"] == "flight" and doc["flight"]["min_hold_s"] == 3.0
    assert doc["flight"]["firmware"] == "ardupilot" and doc["feasible"]
    capsys.readouterr()
    wpl = tmp_path / "m.waypoints"
    base = ["export", str(out), "--problem", str(CAMPUS), "--release", "none"]
    assert main([*base, "-f", "wpl", "-o", str(wpl)]) == 0
    holds = [
        float(r.split("\t")[4])
        for r in wpl.read_text().splitlines()[1:]
        if r.split("\t")[3] == "19"
    ]
    assert holds and min(holds) >= 3.0
    assert main([*base, "-f", "wpl", "--min-hold", "2"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--min-hold" in err and "3 s" in err


def test_cruise_plan_of_a_flight_problem_is_judged_as_cruise(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    prob = tmp_path / "p.json"
    prob.write_text(json.dumps(_doc(timing="flight", flight={"firmware": "px4"})))
    out = tmp_path / "plan.json"
    assert (
        main(["plan", str(prob), "--timing", "cruise", "--method", "greedy", "-o", str(out)]) == 0
    )
    doc = json.loads(out.read_text())
    assert doc["timing"] == "cruise" and "flight" not in doc
    capsys.readouterr()
    assert main(["export", str(out), "--problem", str(prob), "-f", "geojson"]) == 0


def test_evaluate_takes_the_timing_options(capsys: pytest.CaptureFixture[str]) -> None:
    base = ["evaluate", str(CAMPUS), "--order", "newnham-college", "--speeds", "8", "--json"]
    assert main(base) == 0
    cruise = json.loads(capsys.readouterr().out)
    assert main([*base, "--timing", "flight", "--firmware", "px4", "--min-hold", "4"]) == 0
    flight = json.loads(capsys.readouterr().out)
    assert cruise["timing"] == "cruise" and flight["timing"] == "flight"
    assert flight["stops"][0]["arrive_s"] > cruise["stops"][0]["arrive_s"]
    assert flight["flight"]["min_hold_s"] == 4.0
    assert main([*base, "--min-hold", "4"]) == 2
    assert "--min-hold" in capsys.readouterr().err


def _no_bays(doc: dict[str, Any]) -> dict[str, Any]:
    doc.pop("payload_bays", None)
    for w in doc["waypoints"]:
        w.pop("bay", None)
    return doc


def test_winch_and_px4_gripper(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A winch hook holds one parcel, like a gripper; PX4 missions that use a gripper
    carry a one-line warning about PX4's payload deliverer."""
    prob = tmp_path / "p.json"
    prob.write_text(json.dumps(_no_bays(_doc())))
    assert main(["export", str(prob), "-f", "qgc", "--release", "winch"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--release winch" in err and "\n" not in err
    one = tmp_path / "one.json"
    doc = _no_bays(_doc())
    doc["waypoints"] = doc["waypoints"][:1]
    one.write_text(json.dumps(doc))
    assert main(["export", str(one), "-f", "qgc", "--release", "winch"]) == 0
    assert "PD_GRIPPER_EN" not in capsys.readouterr().err
    assert main(["export", str(one), "-f", "qgc", "--firmware", "px4"]) == 0
    err = capsys.readouterr().err.strip()
    assert "PD_GRIPPER_EN" in err and "\n" not in err
    assert main(["export", str(one), "-f", "qgc", "--firmware", "px4", "--release", "none"]) == 0
    assert "PD_GRIPPER_EN" not in capsys.readouterr().err
    assert main(["export", str(one), "-f", "wpl"]) == 0
    assert "PD_GRIPPER_EN" not in capsys.readouterr().err
    # the campus example's bays are servos; its pickup grabs with the gripper unless none
    assert main(["export", str(CAMPUS), "-f", "qgc", "--firmware", "px4"]) == 0
    assert "PD_GRIPPER_EN" in capsys.readouterr().err
    assert main(["export", str(CAMPUS), "-f", "qgc", "--release", "none"]) == 0
    assert "PD_GRIPPER_EN" not in capsys.readouterr().err


def test_a_solver_that_never_fits_gives_the_plan_that_visits_nothing() -> None:
    """A (fake) solver that ignores the reduced budget: every attempt is judged infeasible
    in flight, the bound is tried last, and the plan returned visits nothing."""
    p = with_timing(load_problem(CAMPUS), "flight", "px4")
    everything = [w.id for w in p.waypoints]
    calls: list[float] = []

    def stubborn(q: Problem) -> Plan:
        calls.append(q.energy_budget_wh)
        return evaluate(q, everything, [8.0] * (len(everything) + 1), method="stubborn")

    plan = judge_repaired(p, stubborn)
    assert plan.order == () and plan.feasible and plan.method == "repair"
    assert "every waypoint is skipped" in plan.stats["repair"]["how"]
    assert calls[0] == p.energy_budget_wh and calls == sorted(calls, reverse=True)
    assert len(calls) == len(plan.stats["repair"]["budget_reductions_wh"]) + 1
    assert plan.stats["repair"]["budget_reductions_wh"][-1] == pytest.approx(
        overhead_bound_wh(p), abs=1e-5
    )
