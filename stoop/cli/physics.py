"""`stoop envelope`, `stoop trace`, `stoop converge`: the physics, one look at a time."""

from __future__ import annotations

import json
import math
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from stoop.cli._app import app, console, console_err
from stoop.cli._options import Prey, PreyOpt, PreyOrAll
from stoop.codes import MOTION_CODES
from stoop.errors import ConfigError
from stoop.paper import difference_text


class SpeciesChoice(str, Enum):
    falcon = "falcon"
    starling = "starling"
    all = "all"


def _fmt(x: float, digits: int = 3) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}g}"


#: Table 5's measures as `stoop converge` prints them (the JSON keeps the long names).
SHORT_MEASURE = {
    "distance predator to prey (m)": "distance (m)",
    "speed predator (m/s)": "falcon speed (m/s)",
    "acceleration predator (m/s²)": "falcon accel. (m/s²)",
    "speed prey (m/s)": "prey speed (m/s)",
    "acceleration prey (m/s²)": "prey accel. (m/s²)",
}


@app.command()
def envelope(
    species: Annotated[SpeciesChoice, typer.Option(help="Which bird.")] = SpeciesChoice.all,
    config: Annotated[Path | None, typer.Option(
        help="Scenario TOML: its birds, air and flight readings (roll moment included).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON only.")] = False,
    plot: Annotated[Path | None, typer.Option(help="Write the Fig 3 panels to this PNG.")] = None,
) -> None:
    """Flight-performance envelope (paper Fig 3) with the paper's numbers beside ours, and
    the Fig 3 statements (a)-(c) on roll and load scored under each roll-moment reading."""
    from stoop.config import load_scenario
    from stoop.envelope import UNITS, summary
    from stoop.fig3claims import score_all, verdict_text
    from stoop.model import Model
    from stoop.paper import ENVELOPE

    model = Model() if config is None else load_scenario(config).model
    flown = dict(zip(("falcon", "starling"), model.flown_species(), strict=True))
    air, rule, moment = model.atmosphere, model.flight.mode_rule, model.flight.roll_moment
    names = list(flown) if species is SpeciesChoice.all else [species.value]
    result: dict = {n: summary(flown[n], air, rule, moment) for n in names}
    claims = score_all(flown["falcon"], flown["starling"], air, rule)
    if plot is not None:
        from stoop.envelope import plot_envelope

        plot_envelope([flown[n] for n in names], plot, moment)
        console_err.print(f"wrote {plot}", highlight=False)
    if as_json:
        result["readings"] = {"flight.mode_rule": rule, "flight.roll_moment": moment,
                              "flight.wing_area": model.flight.wing_area}
        result["fig3_claims"] = {m: c.to_dict() for m, c in claims.items()}
        typer.echo(json.dumps(result, indent=2))
        return
    for n in names:
        t = Table(title=f"{n}: flight envelope (MODEL §10), roll moment {moment!r}")
        for c in ("quantity", "unit", "stoop", "paper", "difference"):
            t.add_column(c, justify="right" if c != "quantity" else "left")
        for k, v in result[n].items():
            ref = ENVELOPE[n].get(k)
            if ref is None:
                paper_s, diff_s = "—", "—"
            else:
                lo, hi = ref
                paper_s = _fmt(lo) if lo == hi else f"{_fmt(lo)}–{_fmt(hi)}"
                diff_s = difference_text(v, lo, hi, relative=True)
            t.add_row(k, UNITS[k], _fmt(v, 4), paper_s, diff_s)
        console.print(t)
    t = Table(title="Fig 3 statements per roll-moment reading (stoop.fig3claims)")
    for c in ("roll moment", "statement", "verdict"):
        t.add_column(c)
    labels = {"a": "(a) same speed: starling rolls and loads more",
              "b": "(b) falcon matches starling's max roll only near terminal speed",
              "c": "(c) > 100 m/s: falcon exceeds starling's max load and roll"}
    for m, c in claims.items():
        mark = f"{m}{' (this scenario)' if m == moment else ''}: {c.met} of 3"
        for k, line in verdict_text(c).items():
            t.add_row(mark, labels[k], line)
            mark = ""
    console.print(t)
    console.print(
        "Load factor: the paper's 2.5 at 20–22 m/s is 'excluding gravity', shown here as "
        "L/W = 3.5. Minimum level speed: the paper's is below the stall speed that "
        "c_l,max = 1.6 implies (MODEL §10)."
    )


@app.command("trace")
def trace_cmd(
    prey: PreyOpt = Prey.jinking,
    N: Annotated[float, typer.Option("--N", help="Navigation constant.")] = 2.8,
    altitude: Annotated[float, typer.Option(help="Falcon altitude above prey, m.")] = 1500.0,
    distance: Annotated[float, typer.Option(help="Horizontal distance, m.")] = 641.0,
    azimuth: Annotated[float, typer.Option(help="Azimuth of the falcon, rad.")] = 0.0,
    seed: Annotated[int, typer.Option(help="Seed of the random streams.")] = 0,
    config: Annotated[Path | None, typer.Option(help="Scenario TOML for the model.")] = None,
    out: Annotated[Path | None, typer.Option(help="Write the trajectory (Parquet).")] = None,
    every: Annotated[int, typer.Option(help="Record every K steps.")] = 100,
    plot: Annotated[Path | None, typer.Option(help="Draw the 3-D paths to this PNG.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON only.")] = False,
) -> None:
    """Simulate one engagement and report how it ended."""
    from dataclasses import replace

    from stoop.kernel import OUTCOMES, trace
    from stoop.model import Model, PreyMotion

    if every < 1:
        raise ConfigError("--every", every, "an integer >= 1")
    if not (math.isfinite(N) and N >= 0):
        raise ConfigError("--N", N, "a finite number >= 0")
    for flag, v in (("--altitude", altitude), ("--distance", distance), ("--azimuth", azimuth)):
        if not math.isfinite(v):
            raise ConfigError(flag, v, "a finite number")
    if distance < 0:
        raise ConfigError("--distance", distance, "a number >= 0")
    if config is not None:
        from stoop.config import load_scenario

        model = load_scenario(config).model
        model = replace(model, prey_motion=replace(model.prey_motion, motion=prey.value))
    else:
        model = Model(prey_motion=PreyMotion(motion=prey.value))
    res, rec, events = trace(model, N, altitude, distance, azimuth, seed=seed, every=every,
                             events=True)
    r = res[0]
    doc = {
        "outcome": OUTCOMES[int(r["outcome"])],
        "t_end": float(r["t_end"]),
        "min_distance": float(r["min_distance"]),
        "t_min_distance": float(r["t_min_distance"]),
        "falcon_speed_at_min": float(r["falcon_speed_at_min"]),
        "prey_speed_at_min": float(r["prey_speed_at_min"]),
        "falcon_max_speed": float(r["falcon_max_speed"]),
    }
    evasion = model.prey_motion.evasion
    marks: dict[str, float] = {}
    if evasion != "none":  # stoop's own (docs/model.md §7): when the prey saw and reacted
        doc["evasion"] = evasion
        doc["t_detect"] = _finite_or_none(events["t_detect"])
        doc["t_evade"] = _finite_or_none(events["t_evade"])
        marks = {f"{k} (t = {events[t]:.3f} s)": events[t] for k, t in
                 (("prey detects the falcon", "t_detect"), ("evasion begins", "t_evade"))
                 if math.isfinite(events[t])}
    if out is not None:
        from stoop.trajectory import write_trajectory

        write_trajectory(rec, out, doc)
        console_err.print(f"wrote {out}", highlight=False)
    if plot is not None:
        from stoop.trajectory import plot_trajectory

        title = f"{prey.value} prey, N = {N}, {doc['outcome']}"
        if evasion != "none":
            title += f", evasion {evasion}"
        plot_trajectory(rec, plot, title=title, marks=marks)
        console_err.print(f"wrote {plot}", highlight=False)
    if as_json:
        typer.echo(json.dumps(doc, indent=2))
        return
    console.print(
        f"[bold]{doc['outcome']}[/] at t = {doc['t_end']:.4f} s; minimum distance "
        f"{doc['min_distance']:.3f} m at t = {doc['t_min_distance']:.4f} s, falcon speed "
        f"there {doc['falcon_speed_at_min']:.2f} m/s (prey {doc['prey_speed_at_min']:.2f} m/s); "
        f"falcon top speed {doc['falcon_max_speed']:.2f} m/s"
    )
    if evasion != "none":
        seen = "never" if doc["t_detect"] is None else f"at t = {doc['t_detect']:.4f} s"
        began = "never" if doc["t_evade"] is None else f"at t = {doc['t_evade']:.4f} s"
        console.print(f"evasion {evasion}: the prey detected the falcon {seen}, evaded {began}")


def _finite_or_none(x: float) -> float | None:
    """JSON has no inf: an event that never happened is null."""
    return x if math.isfinite(x) else None


@app.command()
def converge(
    prey: PreyOpt = Prey.jinking,
    N: Annotated[float, typer.Option("--N", help="Navigation constant.")] = 2.8,
    altitude: Annotated[float, typer.Option(help="m")] = 800.0,
    distance: Annotated[float, typer.Option(help="m")] = 600.0,
    seed: Annotated[int, typer.Option(help="Seed.")] = 1,
    horizon: Annotated[float, typer.Option(help="Compare only t <= horizon, s.")] = math.inf,
    catch_n: Annotated[
        int,
        typer.Option(help="Also Table 5's catch-success row: M uniform strategies over the "
                     "paper's box, the same strategies and seeds at every dt."),
    ] = 0,
    config: Annotated[Path | None, typer.Option(help="Scenario TOML for the model.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON only.")] = False,
) -> None:
    """Convergence in dt (paper Table 5): e_dt of dt against dt/10, and the catch row."""
    from dataclasses import replace

    from stoop.converge import CATCH_DTS, catch_row, convergence_table
    from stoop.model import Model, PreyMotion
    from stoop.paper import TABLE5, table5_text

    if catch_n < 0:
        raise ConfigError("--catch-n", catch_n, "an integer >= 0")
    if not horizon > 0:
        raise ConfigError("--horizon", horizon, "a number > 0 (seconds)")
    ranges = None
    if config is not None:
        from stoop.config import load_scenario

        sc = load_scenario(config)
        model = replace(sc.model, prey_motion=replace(sc.model.prey_motion, motion=prey.value))
        ranges = sc.ranges
    else:
        model = Model(prey_motion=PreyMotion(motion=prey.value))
    dts = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5)
    tab = convergence_table(model, dts, N, altitude, distance, 0.0, seed, 0, horizon)
    rows = catch_row(model, catch_n, seed, ranges=ranges) if catch_n else []
    if as_json:
        doc = {k: {str(d): v for d, v in row.items()} for k, row in tab.items()}
        if rows:
            doc["catch_row"] = [r.as_dict() for r in rows]
        typer.echo(json.dumps(doc))
        return
    # one row for stoop and one for the paper under short names: fits 80 columns
    t = Table(title=f"e_dt (Eq 100), stoop from {altitude:g} m / {distance:g} m, {prey.value}",
              box=None, pad_edge=False, header_style="bold")
    t.add_column("e_dt at dt (s) =", no_wrap=True)
    t.add_column("")
    for d in dts:
        t.add_column(f"1e{round(math.log10(d))}", justify="right", no_wrap=True)
    for k, row in tab.items():
        ref = TABLE5.get(k, (None,) * 5)
        t.add_row(SHORT_MEASURE.get(k, k), "stoop", *(_fmt(row[d]) for d in dts))
        t.add_row("", "paper", *(_fmt(r) for r in ref), end_section=True)
    console.print(t)
    if rows:
        ct = Table(title=f"Catch success against dt: {catch_n} uniform strategies, {prey.value}"
                   f"\n(Δ: paired with dt = {min(CATCH_DTS):g}, McNemar)", box=None,
                   pad_edge=False, header_style="bold")
        for c in ("dt (s)", "catch % [95 %]", "Δ points [95 %]", "same", "steps/eng.",
                  "wall (s)"):
            ct.add_column(c, justify="right", no_wrap=True)
        for r in rows:
            ct.add_row(
                f"{r.dt:g}", f"{100 * r.rate:.1f} [{100 * r.rate_lo:.1f}, {100 * r.rate_hi:.1f}]",
                f"{100 * r.diff:+.1f} [{100 * r.diff_lo:+.1f}, {100 * r.diff_hi:+.1f}]",
                f"{100 * r.same_outcome:.1f} %", f"{r.steps_mean:,.0f}", f"{r.wall_s:.1f}",
            )
        console.print(ct)
        console.print(f"Paper Table 5, catch success e_dt (%): "
                      f"{table5_text('catch success (%)')} (dt against dt/10).")


@app.command("prey")
def prey_cmd(
    prey: Annotated[PreyOrAll, typer.Option(help="Prey motion.")] = PreyOrAll.all,
    seeds: Annotated[int, typer.Option(help="Flights per motion (engagement indices).")] = 8,
    seed: Annotated[int, typer.Option(help="Seed of the random streams.")] = 0,
    config: Annotated[Path | None, typer.Option(help="Scenario TOML for the model.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON only.")] = False,
) -> None:
    """40 s prey flights alone: the statistics the paper tuned its forcing to (Sec C.2-C.3)."""
    from stoop.model import Model
    from stoop.preystats import FIELDS, paper_value, prey_statistics

    if seeds < 1:
        raise ConfigError("--seeds", seeds, "an integer >= 1")
    if not 0 <= seed < 2**63:
        raise ConfigError("--seed", seed, "an integer in [0, 2**63)")
    if config is not None:
        from stoop.config import load_scenario

        model = load_scenario(config).model
    else:
        model = Model()
    motions = list(MOTION_CODES) if prey is PreyOrAll.all else [prey.value]
    stats = {m: prey_statistics(model, m, seeds, seed) for m in motions}
    readings = {
        "flight.mode_rule": model.flight.mode_rule,
        "flight.wing_area": model.flight.wing_area,
    }
    if as_json:
        doc = {"readings": readings, "flight_s": 40.0, "motions": {}}
        for m, s in stats.items():
            doc["motions"][m] = {
                k: {"stoop": getattr(s, k), "paper": paper_value(k, m)} for k in FIELDS
            }
            doc["motions"][m]["stall_speed"] = s.stall_speed
            doc["motions"][m]["flights"] = s.flights
        typer.echo(json.dumps(doc, indent=2))
        return
    t = Table(
        title=f"Prey alone, {seeds} × 40 s flights (mode_rule = {readings['flight.mode_rule']})"
    )
    t.add_column("statistic")
    t.add_column("unit")
    for m in motions:
        t.add_column(f"{m}\nstoop | paper", justify="right")
    for k, (label, unit) in FIELDS.items():
        cells = []
        for m in motions:
            p = paper_value(k, m)
            cells.append(f"{_fmt(getattr(stats[m], k))} | {'—' if p is None else _fmt(p)}")
        t.add_row(label, unit, *cells)
    console.print(t)
    console.print(
        f"Stall speed {_fmt(next(iter(stats.values())).stall_speed)} m/s (c_l,max, full span). "
        "Roll acceleration: the paper's figure matches the roll rate differenced over 20-30 ms; "
        "per step the bang-bang controller always applies ≈ ω̇_max (docs/model.md §5)."
    )
