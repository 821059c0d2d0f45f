"""The config file, application tokens and ``uavplan serve add-app``."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from uavplan.cli import main
from uavplan.service.config import (
    STARTER_CONFIG,
    AppEntry,
    ConfigError,
    config_from_dict,
    load_config,
    parse_toml,
)
from uavplan.service.tokens import TokenBook, new_token, token_sha256


def test_defaults_are_the_demo() -> None:
    cfg = load_config(None)
    assert (cfg.service.host, cfg.service.port) == ("127.0.0.1", 8750)
    assert cfg.autopilot.connection == "sim"
    assert cfg.drone.profile == "quad-1kg"
    assert cfg.apps == ()


def test_starter_config_parses(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(STARTER_CONFIG)
    cfg = load_config(path)
    assert cfg.service.journal == tmp_path / "uavplan-journal.sqlite3"
    assert cfg.depot == (52.19826, 0.12056)


@pytest.mark.parametrize(
    ("doc", "key"),
    [
        ({"service": {"quiet_s": 0}}, "service.quiet_s"),
        ({"service": {"quiet_s": "soon"}}, "service.quiet_s"),
        ({"service": {"listen": "localhost"}}, "service.listen"),
        ({"service": {"listen": "127.0.0.1:99999"}}, "service.listen"),
        ({"service": {"method": "magic"}}, "service.method"),
        ({"service": {"colour": "red"}}, "service.colour"),
        ({"drone": {"drone": "no-such-drone"}}, "drone.drone"),
        ({"drone": {"drone": {"profile": "quad-1kg", "battery_wh": -1}}}, "drone.drone.battery_wh"),
        ({"drone": {"depot": {"lat": 95, "lon": 0}}}, "drone.depot"),
        ({"autopilot": {"connection": "carrier-pigeon"}}, "autopilot.connection"),
        ({"autopilot": {"firmware": "betaflight"}}, "autopilot.firmware"),
        ({"autopilot": {"altitude_m": 20000}}, "autopilot.altitude_m"),
        ({"autopilot": {"release": "parachute"}}, "autopilot.release"),
        ({"apps": [{"name": "a"}]}, "apps[0].token_sha256"),
        ({"apps": [{"name": "a", "token_sha256": "00" * 32, "operator": "yes"}]}, "apps[0]"),
        (
            {"apps": [{"name": "a", "token_sha256": "0" * 64}] * 2},
            "apps[1].name",
        ),
        ({"extra": {}}, "extra"),
    ],
)
def test_config_errors_name_the_key(doc: dict[str, object], key: str) -> None:
    with pytest.raises(ConfigError) as err:
        config_from_dict(doc)
    msg = str(err.value)
    assert msg.startswith(key), msg
    assert "\n" not in msg


def test_serve_with_bad_config_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[service]\nquiet_s = -3\n")
    assert main(["serve", "--config", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "service.quiet_s" in err[0]
    path.write_text("[service\n")
    assert main(["serve", "--config", str(path)]) == 2
    assert main(["serve", "--config", str(tmp_path / "missing.toml")]) == 2


def test_add_app_prints_token_once_and_stores_only_its_hash(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "service.toml"
    path.write_text(STARTER_CONFIG)
    assert main(["serve", "add-app", "pharmacy", "--config", str(path)]) == 0
    token = capsys.readouterr().out.strip()
    assert main(["serve", "add-app", "ops", "--operator", "--config", str(path)]) == 0
    op_token = capsys.readouterr().out.strip()
    text = path.read_text()
    assert token not in text and op_token not in text
    assert token_sha256(token) in text
    cfg = load_config(path)
    book = TokenBook(cfg.apps)
    assert book.lookup(token) == AppEntry("pharmacy", token_sha256(token), False)
    found = book.lookup(op_token)
    assert found is not None and found.operator
    # a second app of the same name is refused, the file unchanged
    assert main(["serve", "add-app", "pharmacy", "--config", str(path)]) == 2
    assert path.read_text() == text
    assert main(["serve", "add-app", "bad name!", "--config", str(path)]) == 2


def test_serve_refuses_a_config_without_apps(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "service.toml"
    path.write_text(STARTER_CONFIG)
    assert main(["serve", "--config", str(path)]) == 2
    assert "apps" in capsys.readouterr().err


@given(st.lists(st.text(min_size=1, max_size=40), min_size=1, max_size=6, unique=True))
def test_token_book_finds_each_token_and_nothing_else(tokens: list[str]) -> None:
    apps = [AppEntry(f"a{i}", token_sha256(t)) for i, t in enumerate(tokens)]
    book = TokenBook(apps)
    for app, t in zip(apps, tokens, strict=True):
        assert book.lookup(t) == app
    assert book.lookup(new_token()) is None
    assert book.lookup("") is None or "" in tokens


def test_parse_toml_of_app_blocks_round_trips() -> None:
    from uavplan.service.config import app_block

    entry = AppEntry("lab-samples", token_sha256("t"), True)
    doc = parse_toml(app_block(entry))
    assert config_from_dict(doc).apps == (entry,)
