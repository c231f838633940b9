"""``drivetrain identify``: modes and damping of a measured ringing signal (a tip-in, a free
decay) by the matrix pencil, with bootstrap confidence intervals and a stabilisation diagram."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from drivetrain.cli._common import (
    ForceOpt,
    check_out_dir,
    console,
    flag_interval,
    print_json,
    user_errors,
)
from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.analysis.identification import ModalIdentification


def register(app: typer.Typer) -> None:
    app.command("identify")(identify)


def identify(
    file: Annotated[Path, typer.Argument(help="Measurement: CSV with 'name [unit]' headers and "
                                              "a time column, or MDF4.")],
    channel: Annotated[str, typer.Option("--channel", "-c", help="The ringing channel.")],
    start: Annotated[float | None, typer.Option(
        "--start", help="First time used [s], after a tip-in's rise (default: the first "
                        "sample).")] = None,
    end: Annotated[float | None, typer.Option(
        "--end", help="Last time used [s] (default: the last sample).")] = None,
    band: Annotated[str | None, typer.Option(
        "--band", help="Frequency band of the modes, LO:HI [Hz] (default 2/T : 0.4 fs).")]
    = None,
    bootstrap: Annotated[int, typer.Option(
        "--bootstrap", help="Bootstrap records for the 95 % intervals (0: none).")] = 100,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the bootstrap.")] = 0,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", callback=check_out_dir,
        help="Write identification.json and stabilisation.png to this folder.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    force: ForceOpt = False,
) -> None:
    """Frequencies, damping ratios and amplitudes of the modes in a ringing signal.

    The matrix pencil (Hua & Sarkar 1990) on the record from --start: the offset and a tip-in's
    step are fitted as real poles, the model order is chosen by the singular-value threshold of
    Gavish & Donoho (2014), the modes are the stable poles of the stabilisation diagram inside
    --band, with 95 % residual-bootstrap intervals. Example:

    \b
    drivetrain identify run.mf4 --channel acceleration --start 0.55 --band 1:20 --json
    """
    from drivetrain.analysis.identification import identify_modes
    from drivetrain.io.measurements import load_measurement

    with user_errors():
        lohi = flag_interval(band, "--band", "Hz", "1:20", names=("LO", "HI"), nonnegative=True)
        if bootstrap < 0:
            raise ParameterError("must be >= 0", key="--bootstrap", value=bootstrap)
        channels = load_measurement(file)
        if channel not in channels:
            raise ParameterError(f"no channel '{channel}' in {file}; channels are "
                                 f"{', '.join(channels)}", key="--channel", value=channel)
        ch = channels[channel]
        try:
            result = identify_modes(ch.time, ch.values, start=start, end=end, band=lohi,
                                    bootstrap=bootstrap, seed=seed, channel=channel,
                                    unit=ch.unit)
        except ParameterError as exc:
            typed = {"start": ("--start", start), "end": ("--end", end),
                     "band": ("--band", band)}.get(str(exc.key))
            if typed is None:
                raise ParameterError(exc.reason, source=file, key=channel) from None
            raise ParameterError(exc.reason, key=typed[0], value=typed[1],
                                 expected=exc.expected) from None
    if out is not None:
        _write(out, result)
    if as_json:
        print_json(result.to_dict())
    else:
        _print(result)


def _write(out: Path, result: ModalIdentification) -> None:
    from drivetrain.io import atomic_output_dir
    from drivetrain.plotting.save import figure_bytes

    with user_errors(), atomic_output_dir(out) as tmp:
        text = json.dumps(result.to_dict(), indent=2, allow_nan=False) + "\n"
        (tmp / "identification.json").write_text(text, encoding="utf-8")
        (tmp / "stabilisation.png").write_bytes(figure_bytes(result.plot(), "png",
                                                             dpi=110))


def _print(result: ModalIdentification) -> None:
    from rich.table import Table

    attrs = result.dataset.attrs
    table = Table(title=f"{attrs['channel']}: modes {attrs['start']:g}..{attrs['end']:g} s, "
                        f"band {attrs['band_low']:g}..{attrs['band_high']:g} Hz, model order "
                        f"{attrs['order']}")
    for col in ("frequency [Hz]", "95 % interval", "damping ratio", "95 % interval",
                f"amplitude [{attrs['unit']}]"):
        table.add_column(col, justify="right")
    for mode in result.to_dict()["modes"]:
        fl, fh = mode["frequency_ci_hz"]
        zl, zh = mode["damping_ci"]
        table.add_row(f"{mode['frequency_hz']:.4f}", f"{fl:.4f}..{fh:.4f}",
                      f"{mode['damping_ratio']:.4f}", f"{zl:.4f}..{zh:.4f}",
                      f"{mode['amplitude']:.4g}")
    console.print(table)
    if not result.frequencies_hz.size:
        console.print("no stable mode in the band")
