"""Hypothesis strategies shared by the property-based tests."""

from __future__ import annotations

from hypothesis import strategies as st

from tests.helpers import local_problem
from uavplan.problem import Problem


@st.composite
def problems(draw: st.DrawFn, max_n: int = 6, min_n: int = 1) -> Problem:
    """Random small problems: deliveries and pickups, deadlines from tight to loose,
    service times, partial charges (energy-short instances), and speed ranges that reach
    past the maximum-range speed so that speed trades against energy."""
    n = draw(st.integers(min_n, max_n))
    coord = st.floats(-1500, 1500, allow_nan=False)
    wps = []
    for i in range(n):
        wps.append(
            {
                "id": f"w{i}",
                "x_m": draw(coord),
                "y_m": draw(coord),
                "payload_kg": draw(st.floats(-0.1, 0.15, allow_nan=False)),
                "deadline_s": draw(st.floats(0, 900, allow_nan=False)),
                "app": draw(st.sampled_from(["a", "b", "c"])),
                "service_s": draw(st.sampled_from([0.0, 0.0, 5.0, 20.0])),
            }
        )
    drone = {
        "initial_charge": draw(st.sampled_from([1.0, 0.6, 0.35, 0.25])),
        "v_min_ms": draw(st.sampled_from([2.0, 3.0])),
        "v_max_ms": draw(st.sampled_from([8.0, 12.0, 14.0])),
        "speed_step_ms": draw(st.sampled_from([1.0, 2.0])),
    }
    return local_problem(wps, **drone)


def draw_order_and_speeds(data: st.DataObject, problem: Problem) -> tuple[list[int], list[float]]:
    """Any order of a subset of the waypoints (indices) and a speed level (m/s) per leg."""
    n = problem.n
    order = data.draw(
        st.permutations(range(n)).flatmap(lambda p: st.integers(0, n).map(lambda k: list(p[:k])))
    )
    levels = [float(v) for v in problem.drone.speed_levels_ms]
    speeds = data.draw(
        st.lists(st.sampled_from(levels), min_size=len(order) + 1, max_size=len(order) + 1)
    )
    return order, speeds
