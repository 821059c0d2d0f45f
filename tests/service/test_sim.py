"""The simulated vehicle on MAVSDK's server plugins, driven by the service's MAVLink link:
the upload arrives intact, the flight follows the items in scaled time, progress comes back
as MISSION_CURRENT, the energy follows the power model, and it lands disarmed."""

from __future__ import annotations

import math
import time

import pytest

import uavplan
from tests.helpers import EXAMPLES
from uavplan.formats.mavlink_items import upload_items
from uavplan.service.clock import Clock
from uavplan.service.config import config_from_dict

pytest.importorskip("mavsdk")


def test_sim_flies_the_uploaded_mission() -> None:
    from uavplan.service.runner import make_vehicle
    from uavplan.service.sim import SimVehicle

    cfg = config_from_dict({"autopilot": {"sim_speedup": 400}})
    problem = uavplan.load_problem(EXAMPLES / "campus_deliveries.json")
    plan = uavplan.solve(problem, "greedy")
    clock = Clock(400)
    link = make_vehicle(cfg, clock)
    try:
        sim = link._sim  # type: ignore[attr-defined]
        assert isinstance(sim, SimVehicle)
        assert link.firmware() == "px4"  # a generic autopilot: no home item
        items = upload_items(plan, cfg.autopilot.mission_options("px4"))
        releases = [s.payload_kg for s in plan.stops]
        ms = link.fly(items, releases)
        assert ms < 2000
        until = time.monotonic() + 5
        while not sim.items and time.monotonic() < until:
            time.sleep(0.01)
        assert [(it.seq, it.command, it.x, it.y) for it in sim.items] == [
            (it.seq, it.command, it.x, it.y) for it in items
        ]
        seen: list[int] = []
        end = time.monotonic() + 30
        armed_once = False
        while time.monotonic() < end:
            st = link.state()
            armed_once |= st.armed
            if st.mission_current is not None and (not seen or seen[-1] != st.mission_current):
                seen.append(st.mission_current)
            if armed_once and not st.armed:
                break
            time.sleep(0.01)
        else:
            pytest.fail(f"the flight did not end; progress {seen}")
        assert seen == sorted(seen), seen
        assert seen[-1] == len(items)
        st = link.state()
        assert st.charge is not None and st.charge < 1.0
        lat, lon = sim.latlon()
        assert math.isclose(lat, problem.depot.lat or 0, abs_tol=1e-5)
        assert math.isclose(lon, problem.depot.lon or 0, abs_tol=1e-5)
        assert sim.alt_m == 0.0
        # energy: the plan's, plus climbing, holding and descending at hover power
        hover = float(cfg.drone.power.hover_power_w(cfg.drone.empty_mass_kg))
        extra_s = 2 * 30 / sim.climb_ms + sum(
            max(s.service_s, 2.0) - s.service_s for s in plan.stops
        )
        assert plan.energy_wh * 0.99 < sim.energy_wh < plan.energy_wh + hover * extra_s / 3600 * 1.6
        # times: the flight took (about) what the plan said, plus climb, descent and holds
        flown = [t for e, t in sim.log if e.startswith("done")][-1]
        assert plan.duration_s < flown < plan.duration_s + extra_s + 1
    finally:
        link.close()


def test_sim_takes_a_mission_replaced_in_flight() -> None:
    """Pause -> upload -> set current -> resume: the vehicle abandons the old list mid-leg and
    flies the new one (here: straight home) without another stop of the old one."""
    from uavplan.service.remainder import first_resume_seq, home_items
    from uavplan.service.runner import make_vehicle
    from uavplan.service.sim import SimVehicle

    cfg = config_from_dict({"autopilot": {"sim_speedup": 100}})
    problem = uavplan.load_problem(EXAMPLES / "campus_deliveries.json")
    plan = uavplan.solve(problem, "greedy")
    link = make_vehicle(cfg, Clock(100))
    try:
        sim = link._sim  # type: ignore[attr-defined]
        assert isinstance(sim, SimVehicle)
        options = cfg.autopilot.mission_options("px4")
        items = upload_items(plan, options)
        link.fly(items, [s.payload_kg for s in plan.stops])
        first_wp = next(it.seq for it in items if it.command == 16)
        end = time.monotonic() + 20
        while time.monotonic() < end:
            cur = link.state().mission_current
            if cur is not None and cur > first_wp:
                break
            time.sleep(0.01)
        mass_before = sim.mass_kg
        home = home_items(cfg, options, 10.0)
        ms = link.replace_mission(home, [], first_resume_seq(options))  # type: ignore[attr-defined]
        assert ms < 5000
        assert [(it.command, it.x, it.y) for it in sim.items] == [
            (it.command, it.x, it.y) for it in home
        ]
        assert sim.mass_kg == mass_before  # nothing dropped by the replacement itself
        n_arrivals = sum(1 for e, _ in sim.log if e.startswith("arrive"))
        end = time.monotonic() + 20
        while time.monotonic() < end:
            if not link.state().armed and not sim.armed:
                break
            time.sleep(0.01)
        else:
            pytest.fail(f"not landed: {sim.index} {sim.mission_mode} {sim.armed} {sim.log[-3:]}")
        # one more arrival only: the depot waypoint of the new list
        assert sum(1 for e, _ in sim.log if e.startswith("arrive")) == n_arrivals + 1
        lat, lon = sim.latlon()
        assert math.isclose(lat, cfg.depot[0], abs_tol=1e-5)
        assert math.isclose(lon, cfg.depot[1], abs_tol=1e-5)
        assert link.state().mission_current == len(home)
    finally:
        link.close()
