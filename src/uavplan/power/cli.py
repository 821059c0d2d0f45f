"""``uavplan power``: show, fit, simulate and fit-logs (a typer sub-app of ``uavplan``).

Bad input raises a :class:`~uavplan.errors.UavplanError` (mostly
:class:`~uavplan.errors.ProfileError`) with one line naming the option or field;
``uavplan.cli.main`` prints it and exits with status 2. Output files are
written atomically (a temporary file, then a rename), so nothing is left half-written.
"""

from __future__ import annotations

import math
import shlex
from pathlib import Path
from typing import Annotated, Any

import typer

from uavplan._files import write_text_atomic
from uavplan.cli_options import Png, WriteTo
from uavplan.errors import ProfileError
from uavplan.jsonio import dumps_json, read_json
from uavplan.power._params import param_value
from uavplan.power.profiles import load_profile

power_app = typer.Typer(
    no_args_is_help=True,
    help="Power models: show a profile's curves, fit profiles from traces or flight logs,"
    " simulate traces.",
    pretty_exceptions_enable=False,
)


def _write_text(path: Path, text: str, what: str = "-o") -> None:
    try:
        write_text_atomic(path, text)
    except OSError as exc:
        raise ProfileError(f"{what}: cannot write {path} ({exc.strerror})") from None


def _text(line: str) -> str:
    """A line of profile metadata as one printable line (escapes, no line breaks)."""
    return " ".join(line.encode("utf-8", "backslashreplace").decode("utf-8").splitlines())


def _command_line(args: list[str]) -> str:
    return "uavplan power " + " ".join(shlex.quote(a) for a in args)


def _floats(text: str, what: str) -> list[float]:
    try:
        vals = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ProfileError(f"{what}: not a list of numbers: {text!r}") from None
    if not vals or not all(math.isfinite(x) and x > 0 for x in vals):
        raise ProfileError(f"{what}: needs positive numbers, got {text!r}")
    return vals


@power_app.command("show")
def show_cmd(
    profile: Annotated[str, typer.Argument(help="Shipped profile name or profile JSON path.")],
    png: Png = None,
    masses: Annotated[
        str | None,
        typer.Option(help="Total masses (kg), comma-separated; default 5 from empty to MTOM."),
    ] = None,
) -> None:
    """Print (and plot) power, energy per metre, speeds and endurance at several masses."""
    from uavplan.power.show import default_masses, plot_profile, summarize

    prof = load_profile(profile)
    ms = _floats(masses, "--masses") if masses else default_masses(prof)
    rows = summarize(prof, ms)
    budget = prof.battery_wh * (1 - prof.reserve_fraction)
    kind = prof.raw["power_model"].get("type", "?") if "power_model" in prof.raw else "?"
    typer.echo(
        f"{prof.name} ({kind}): empty {prof.empty_mass_kg:g} kg, MTOM {prof.max_takeoff_mass_kg:g}"
        f" kg, battery {prof.battery_wh:.1f} Wh, budget {budget:.1f} Wh after"
        f" {prof.reserve_fraction:.0%} reserve, speeds {prof.v_min_ms:g}-{prof.v_max_ms:g} m/s"
    )
    head = (
        f"{'mass kg':>8} {'hover W':>8} {'hover min':>9} {'max m/s':>8} {'E-opt m/s':>9}"
        f" {'min J/m':>8} {'endur m/s':>9} {'min W':>7}"
        f" {'W@' + format(prof.v_min_ms, 'g'):>7} {'W@' + format(prof.v_max_ms, 'g'):>7}"
    )
    typer.echo(head)
    for r in rows:
        typer.echo(
            f"{r.mass_kg:8.3f} {r.hover_power_w:8.2f} {r.hover_endurance_min:9.1f}"
            f" {r.max_speed_ms:8.2f} {r.best_range_speed_ms:9.2f} {r.min_energy_per_m_j:8.3f}"
            f" {r.best_endurance_speed_ms:9.2f} {r.min_power_w:7.2f}"
            f" {r.power_at_v_min_w:7.2f} {r.power_at_v_max_w:7.2f}"
        )
    calibration = prof.raw.get("calibration")
    cal = calibration.get("fit") if isinstance(calibration, dict) else None
    if isinstance(cal, dict):
        held = cal.get("heldout")
        held = held if isinstance(held, dict) else {}
        what = "traces" if "traces" in held else "segments"
        typer.echo(
            _text(
                f"fit: {cal.get('method', '')}; held-out MAPE {held.get('mape_percent', '?')} %"
                f" on {held.get(what, '?')} held-out {what}"
            )
        )
    if png is not None:
        try:
            plot_profile(prof, ms, png)
        except OSError as exc:
            raise ProfileError(f"--png: cannot write {png} ({exc.strerror})") from None
        typer.echo(f"wrote {png}")


@power_app.command("fit")
def fit_cmd(
    traces: Annotated[Path, typer.Option("--traces", help="Thrust traces CSV.")],
    current_curve: Annotated[
        Path, typer.Option("--current-curve", help="Thrust-to-current curve CSV.")
    ],
    output: WriteTo,
    vehicle: Annotated[
        Path | None,
        typer.Option(
            help="Vehicle JSON: a profile without its fitted parts (default: the shipped"
            " paper-1kg vehicle)."
        ),
    ] = None,
    voltage: Annotated[float | None, typer.Option(help="Battery voltage (V).")] = None,
    current_scale: Annotated[
        float | None, typer.Option(help="Multiplier of the curve's current (1).")
    ] = None,
    max_thrust_fraction: Annotated[
        float | None, typer.Option(help="Usable share of the maximum thrust (0..1).")
    ] = None,
) -> None:
    """Fit thrust fraction(mass, speed) to traces and write a thrust_current profile."""
    from importlib import resources

    from uavplan.power.fit import fit_profile

    veh = vehicle or Path(str(resources.files("uavplan.power") / "data" / "vehicle-paper-1kg.json"))
    overrides: dict[str, float] = {}
    for key, val in (
        ("voltage_v", voltage),
        ("current_scale", current_scale),
        ("max_thrust_fraction", max_thrust_fraction),
    ):
        if val is not None:
            if not (math.isfinite(val) and val > 0):
                raise ProfileError(f"--{key.replace('_', '-')}: must be > 0, got {val}")
            overrides[key] = val
    # input files by name (their checksums are recorded too), so the record does not depend
    # on where the command ran
    args = ["fit", "--traces", traces.name, "--current-curve", current_curve.name]
    if vehicle is not None:
        args += ["--vehicle", vehicle.name]
    for key, val in overrides.items():
        args += [f"--{key.replace('_', '-').removesuffix('-v')}", f"{val:g}"]
    doc = fit_profile(traces, current_curve, veh, command=_command_line(args), overrides=overrides)
    text = dumps_json(doc) + "\n"
    _check_profile_text(text, output)
    _write_text(output, text)
    fit = doc["calibration"]["fit"]
    typer.echo(
        f"wrote {output}: thrust-fraction RMSE {fit['rmse_thrust_fraction']}, held-out MAPE"
        f" {fit['heldout']['mape_percent']} % ({fit['heldout']['traces']} traces)"
    )


def _check_profile_text(text: str, output: Path) -> None:
    """Load the profile we are about to write, so a bad one is never written."""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / (output.stem + ".json")
        p.write_text(text, encoding="utf-8")
        load_profile(str(p))


@power_app.command("simulate")
def simulate_cmd(
    output: WriteTo,
    vehicle: Annotated[str, typer.Option(help="crazyflie or quad-1kg.")] = "crazyflie",
    speeds: Annotated[
        str, typer.Option(help="Speeds (m/s): numbers and start:stop:step, comma-separated.")
    ] = "0,3:8:0.5",
    payloads: Annotated[
        str, typer.Option(help="Payloads (kg): numbers and start:stop:step, comma-separated.")
    ] = "0:0.015:0.005",
) -> None:
    """Fly straight legs in RotorPy at each speed and payload; write thrust traces."""
    from rich.console import Console
    from rich.progress import track

    from uavplan.power.simulate import VEHICLES, parse_range, simulate_grid, traces_csv

    if vehicle not in VEHICLES:
        raise ProfileError(f"--vehicle: unknown {vehicle!r} (known: {', '.join(VEHICLES)})")
    sp = parse_range(speeds, "--speeds")
    pl = parse_range(payloads, "--payloads")
    if any(v < 0 for v in sp) or any(m < 0 for m in pl):
        raise ProfileError("--speeds: must be >= 0 m/s, and --payloads >= 0 kg")
    console = Console(stderr=True)
    n = len(sp) * len(pl)

    def bar(it: Any) -> Any:
        return track(it, total=n, description=f"simulating {vehicle}", console=console)

    traces = simulate_grid(vehicle, sp, pl, progress=bar)
    _write_text(output, traces_csv(traces))
    typer.echo(f"wrote {output}: {len(traces)} traces")


@power_app.command("fit-logs")
def fit_logs_cmd(
    logs: Annotated[list[Path], typer.Argument(help="PX4 .ulg files or CMU-layout .csv files.")],
    output: WriteTo,
    payload_kg: Annotated[
        list[float] | None,
        typer.Option("--payload-kg", help="Payload (kg) per ULog, in order; or one for all."),
    ] = None,
    empty_mass_kg: Annotated[
        float | None, typer.Option(help="Vehicle mass without payload (kg).")
    ] = None,
    battery_wh: Annotated[float | None, typer.Option(help="Battery energy (Wh).")] = None,
    vehicle: Annotated[
        Path | None,
        typer.Option(help="Vehicle JSON (profile fields) instead of the two options above."),
    ] = None,
    name: Annotated[str, typer.Option(help="Profile name.")] = "fitted-from-logs",
    min_duration: Annotated[
        float, typer.Option("--min-duration", help="Shortest cruise segment (s).")
    ] = 5.0,
) -> None:
    """Fit P(mass, speed) to cruise segments of flight logs; write a poly profile."""
    from uavplan.power.logs import (
        fit_segments,
        logs_profile,
        read_cmu_csv,
        read_ulog,
        ulog_payloads,
    )

    veh: dict[str, Any] = {"name": name}
    if vehicle is not None:
        loaded = read_json(vehicle, ProfileError)
        if not isinstance(loaded, dict):
            raise ProfileError("--vehicle: must be a JSON object")
        veh.update(loaded)
    if empty_mass_kg is not None:
        veh["empty_mass_kg"] = {"value": empty_mass_kg, "unit": "kg", "source": "command line"}
    if battery_wh is not None:
        veh["battery_wh"] = {"value": battery_wh, "unit": "Wh", "source": "command line"}
    if "empty_mass_kg" not in veh:
        raise ProfileError("--empty-mass-kg: needed (or a --vehicle JSON with empty_mass_kg)")
    if "battery_wh" not in veh and "battery_capacity_mah" not in veh:
        raise ProfileError("--battery-wh: needed (or a --vehicle JSON with the battery)")
    try:
        empty = param_value(veh["empty_mass_kg"], "--vehicle: empty_mass_kg")
    except ValueError as exc:
        raise ProfileError(str(exc)) from None
    if not empty > 0:
        raise ProfileError(f"--empty-mass-kg: must be > 0 kg, got {empty}")
    if not logs:
        raise ProfileError("LOGS: give at least one log file")
    ulogs = [p for p in logs if p.suffix.lower() == ".ulg"]
    csvs = [p for p in logs if p.suffix.lower() == ".csv"]
    other = [p for p in logs if p not in ulogs and p not in csvs]
    if other:
        raise ProfileError(f"{other[0].name}: expected a .ulg or .csv file")
    for p in logs:
        try:
            found = p.is_file()
        except OSError:  # a name too long for the file system
            found = False
        if not found:
            raise ProfileError(f"{p}: no such file")
    kw = {"min_duration_s": min_duration}
    segments = []
    pays = ulog_payloads(ulogs, payload_kg or []) if ulogs else []
    for p, m in zip(ulogs, pays, strict=True):
        segments += read_ulog(p, m, empty, **kw)
    for p in csvs:
        segments += read_cmu_csv(p, empty, **kw)
    fit = fit_segments(segments)
    args = ["fit-logs", *(p.name for p in logs)]
    for m in payload_kg or []:
        args += ["--payload-kg", f"{m:g}"]
    if empty_mass_kg is not None:
        args += ["--empty-mass-kg", f"{empty_mass_kg:g}"]
    if battery_wh is not None:
        args += ["--battery-wh", f"{battery_wh:g}"]
    if vehicle is not None:
        args += ["--vehicle", vehicle.name]
    doc = logs_profile(fit, segments, veh, command=_command_line(args))
    doc.setdefault("reserve_fraction", {"value": 0.2, "unit": "1", "source": "default"})
    text = dumps_json(doc) + "\n"
    _check_profile_text(text, output)
    _write_text(output, text)
    typer.echo(
        f"wrote {output}: {fit.n_segments} cruise segments, RMSE {fit.rmse_w} W,"
        f" held-out MAPE {fit.heldout_mape_percent} % ({fit.n_heldout} segments)"
    )
