"""The mission upload against a vehicle that loses, repeats, reorders and refuses messages,
or says nothing: the upload succeeds whole or fails cleanly, and a mission is started only
after a whole, acknowledged upload."""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest

import uavplan
from tests.helpers import EXAMPLES
from tests.service.mavpeer import MAV_AUTOPILOT_ARDUPILOTMEGA, Faults, FaultyVehicle
from uavplan.formats.mavlink_items import MissionItem, upload_items
from uavplan.formats.mission import MissionOptions
from uavplan.service.link import MavlinkLink, check_items, pymavlink_address
from uavplan.service.planner import LinkError


def _items(firmware: str = "px4") -> list[MissionItem]:
    problem = uavplan.load_problem(EXAMPLES / "campus_deliveries.json")
    plan = uavplan.solve(problem, "greedy")
    return upload_items(plan, MissionOptions(firmware=firmware))


@pytest.fixture(scope="module")
def items() -> list[MissionItem]:
    return _items()


def _link(peer: FaultyVehicle, firmware: str = "auto") -> MavlinkLink:
    return MavlinkLink(
        f"udpout://127.0.0.1:{peer.port}", firmware=firmware, timeout_s=0.15, retries=3
    )


@pytest.fixture
def pair(request: pytest.FixtureRequest) -> Iterator[tuple[FaultyVehicle, MavlinkLink]]:
    peer = FaultyVehicle(request.param)
    link = _link(peer)
    assert link.wait_connected(5)
    yield peer, link
    link.close()
    peer.close()


def _same(got: object, it: MissionItem) -> bool:
    g = got
    params_ok = all(
        (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b)
        for a, b in (
            (g.param1, it.param1),  # type: ignore[attr-defined]
            (g.param2, it.param2),  # type: ignore[attr-defined]
            (g.param3, it.param3),  # type: ignore[attr-defined]
            (g.param4, it.param4),  # type: ignore[attr-defined]
        )
    )
    return bool(
        params_ok
        and (g.seq, g.frame, g.command, g.current, g.x, g.y)  # type: ignore[attr-defined]
        == (it.seq, it.frame, it.command, it.current, it.x, it.y)
    )


GOOD_FAULTS = [
    Faults(),
    Faults(drop={3}),
    Faults(repeat={2, 7}),
    Faults(order=None, drop={0}),
]


@pytest.mark.parametrize(
    "pair", GOOD_FAULTS, indirect=True, ids=["clean", "drop", "repeat", "drop0"]
)
def test_upload_survives_lost_and_repeated_requests(
    pair: tuple[FaultyVehicle, MavlinkLink], items: list[MissionItem]
) -> None:
    peer, link = pair
    link.fly(items)
    assert peer.accepted
    assert sorted(peer.items) == list(range(len(items)))
    assert all(_same(peer.items[i], it) for i, it in enumerate(items))
    assert peer.started()


def test_upload_in_any_order_the_vehicle_asks(items: list[MissionItem]) -> None:
    order = list(range(len(items)))
    order[2], order[5] = order[5], order[2]
    order.reverse()
    peer = FaultyVehicle(Faults(order=order))
    link = _link(peer)
    try:
        link.fly(items)
        assert peer.accepted and sorted(peer.items) == list(range(len(items)))
        assert all(_same(peer.items[i], it) for i, it in enumerate(items))
    finally:
        link.close()
        peer.close()


@pytest.mark.parametrize(
    ("faults", "words"),
    [
        (Faults(nack_at=4), "refused"),
        (Faults(silent=True), "no answer"),
        (Faults(early_ack=5), "only"),
    ],
    ids=["nack", "silent", "early-ack"],
)
def test_failed_upload_is_clean_and_starts_nothing(
    faults: Faults, words: str, items: list[MissionItem]
) -> None:
    peer = FaultyVehicle(faults)
    link = _link(peer)
    try:
        assert link.wait_connected(5)
        with pytest.raises(LinkError, match=words):
            link.fly(items)
        assert not peer.started(), "a mission was started after a failed upload"
    finally:
        link.close()
        peer.close()


def test_no_vehicle_at_all_fails_cleanly(items: list[MissionItem]) -> None:
    link = MavlinkLink("udpin://127.0.0.1:0", timeout_s=0.05, retries=1)
    try:
        with pytest.raises(LinkError, match="heartbeat"):
            link.fly(items)
    finally:
        link.close()


def test_ardupilot_gets_home_first_and_its_start_sequence() -> None:
    items = _items("ardupilot")
    assert items[0].frame == 0 and items[0].current == 0 and items[1].current == 1
    peer = FaultyVehicle(Faults(), autopilot=MAV_AUTOPILOT_ARDUPILOTMEGA)
    link = _link(peer)
    try:
        assert link.firmware() == "ardupilot"
        link.fly(items)
        cmds = [c[0] for c in peer.commands if c[0] != 511]
        assert cmds == [176, 400, 300]  # GUIDED, arm, MISSION_START
        assert peer.commands[[c[0] for c in peer.commands].index(176)][2] == 4  # GUIDED
        # ArduPilot streams little until asked: the link asks for MISSION_CURRENT's interval
        assert any(c[0] == 511 and c[1] == 42 for c in peer.commands)
    finally:
        link.close()
        peer.close()


def test_px4_start_is_mission_mode_then_arm(items: list[MissionItem]) -> None:
    peer = FaultyVehicle(Faults())
    link = _link(peer)
    try:
        link.fly(items)
        cmds = [c for c in peer.commands if c[0] != 511]
        assert [c[0] for c in cmds] == [176, 400]
        assert cmds[0][1:] == (1, 4, 4)  # custom mode AUTO.MISSION
    finally:
        link.close()
        peer.close()


def test_lists_breaking_the_numbering_rules_are_refused(items: list[MissionItem]) -> None:
    from dataclasses import replace

    with pytest.raises(LinkError, match="seq"):
        check_items([replace(items[0], seq=1), *items[1:]])
    with pytest.raises(LinkError, match="current"):
        check_items([replace(it, current=1) for it in items])
    with pytest.raises(LinkError):
        check_items([])


def test_addresses() -> None:
    assert pymavlink_address("udpin://0.0.0.0:14550") == ("udpin:0.0.0.0:14550", None)
    assert pymavlink_address("tcp://127.0.0.1:5760") == ("tcp:127.0.0.1:5760", None)
    assert pymavlink_address("serial:///dev/ttyACM0:57600") == ("/dev/ttyACM0", 57600)
