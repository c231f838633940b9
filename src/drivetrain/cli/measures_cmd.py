"""``drivetrain measures``: ranked palliation measures, how much to change, trade-off and Pareto
front (paper §4.3-4.4 and beyond)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, cast

import typer

from drivetrain.cli._common import (
    DEFAULT_VEHICLE,
    ForceOpt,
    check_out_dir,
    console,
    flag_errors,
    print_json,
    user_errors,
)
from drivetrain.cli._methodology import (
    MODIFY_HELP,
    USE_CASE_HELP,
    base_vehicle,
    check_use_case_flags,
    json_text,
    parse_formats,
    parse_groups,
    parse_targets,
    write_figure,
)
from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.methodology.measures import MeasureRanking
    from drivetrain.methodology.pareto import ParetoFront
    from drivetrain.methodology.tradeoff import TargetVariation, TradeOff

_Pair = tuple[float, float]  # a point of the first two use cases (the axes of the Pareto figure)

def register(app: typer.Typer) -> None:
    app.command("measures")(measures)


def measures(
    vehicle: Annotated[str, typer.Argument(help="Built-in vehicle name or TOML file.")] =
    DEFAULT_VEHICLE,
    use_case: Annotated[list[str] | None, typer.Option("--use-case", "-u", help=USE_CASE_HELP)]
    = None,
    modify: Annotated[str | None, typer.Option("--modify", "-m", help=MODIFY_HELP)] = None,
    factor: Annotated[float, typer.Option(
        "--factor", help="Nominal size of a measure: its largest factor (default 2, as in the "
                         "paper's mod1).")] = 2.0,
    top: Annotated[int, typer.Option("--top", "-n", help="Rows of each ranking to print.")] = 8,
    kind: Annotated[list[str] | None, typer.Option(
        "--kind", help="Vary only 'stiffness' or 'inertia' parameters (repeatable).")] = None,
    tie: Annotated[list[str] | None, typer.Option(
        "--tie", help="Tie parameters that vary by one factor, e.g. 'c7+c8' (repeatable). "
                      "Default: symmetric pairs (same group and value) are tied.")] = None,
    no_ties: Annotated[bool, typer.Option("--no-ties", help="Vary every element alone.")] =
    False,
    exclude: Annotated[list[str] | None, typer.Option(
        "--exclude", help="Elements not to vary (repeatable).")] = None,
    pair: Annotated[str | None, typer.Option(
        "--pair", help="The pair for --target/--pareto, e.g. 'c7+c8, c2' (default: the top "
                       "ranked pair).")] = None,
    target: Annotated[list[str] | None, typer.Option(
        "--target", "-t", help="Target frequency of a use case, e.g. 'shuffle=2.8 Hz' "
                               "(repeatable): how much the pair must change to reach it.")]
    = None,
    pareto: Annotated[bool, typer.Option(
        "--pareto", help="Pareto front and best balanced trade-off of the pair within "
                         "--max-factor.")] = False,
    max_factor: Annotated[float, typer.Option(
        "--max-factor", help="Admissible factors 1/F..F for the trade-off and Pareto front.")]
    = 4.0,
    points: Annotated[int, typer.Option("--points", help="Pareto grid points per parameter.")]
    = 41,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", callback=check_out_dir,
        help="Write the rankings (CSV, JSON) and figures (conflict map, Pareto front) to this "
             "folder.")] = None,
    formats: Annotated[str, typer.Option("--format", help="Figure formats, comma separated.")]
    = "png,svg,pdf",
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    force: ForceOpt = False,
) -> None:
    """Palliation measures: parameters and pairs that move every use case the wanted way.

    Levers are single parameters moved in the direction that helps one use case, ranked by
    their net first-order gain. Pairs (the paper's recipe, §4.3: one high for shuffle and low
    for cyclic irregularity, one the reverse) are ranked by the balanced gain t*, the largest
    improvement every use case gets per unit log-change (eq. 19). Each is shown at its nominal
    size with the first-order (eq. 19) and the exact frequencies. With --target: the exact
    factors of the pair that reach the target frequencies; with --pareto: the best trade-off
    and the Pareto front within bounds. Example:

    \b
    drivetrain measures --pair "c7+c8, c2" -t shuffle=2.8Hz -t cyclic_irregularity=15.5Hz --pareto
    """
    from drivetrain.methodology.groups import groups_from, parse_group
    from drivetrain.methodology.measures import rank_measures
    from drivetrain.methodology.pareto import pareto_front
    from drivetrain.methodology.tradeoff import best_tradeoff, variation_for_targets

    with user_errors():
        if top < 1:
            raise ParameterError("must be at least 1: the rows of each ranking to print",
                                 key="--top", value=top, expected="an integer >= 1")
        car = base_vehicle(vehicle, modify)
        fig_formats = parse_formats(formats)
        check_use_case_flags(car, use_case)
        if no_ties and tie:
            raise ParameterError("--tie and --no-ties exclude each other", key="--tie")
        ties: Any = "none"
        if not no_ties:
            ties = "symmetric"
            if tie:
                with flag_errors("--tie", ", ".join(tie)):
                    ties = [parse_group(t) for t in tie]
                    groups_from(car, list(tie))
        if exclude:
            with flag_errors("--exclude", ", ".join(exclude)):
                groups_from(car, list(exclude))
        groups = parse_groups(pair)
        if groups is not None:
            with flag_errors("--pair", pair):
                groups_from(car, groups)  # names checked now, before any computation
        targets = parse_targets(target)
        try:
            ranking = rank_measures(car, use_case, ties=ties, kinds=kind or ("inertia",
                                                                             "stiffness"),
                                    exclude=exclude or (), factor=factor)
        except ValueError as exc:
            if isinstance(exc, ParameterError):
                raise
            raise ParameterError(str(exc), key="--factor", value=factor) from None
        if groups is None and (target or pareto):
            if not ranking.pairs:
                raise ParameterError("no pair solves the conflict; give one with --pair",
                                     key="--pair")
            groups = [g.label for g in ranking.pairs[0].groups]
        fit = (variation_for_targets(car, targets, groups, use_cases=use_case)
               if targets and groups else None)
        trade = front = None
        if pareto and groups:
            trade = best_tradeoff(car, groups, use_cases=use_case, max_factor=max_factor)
            front = pareto_front(car, groups, use_cases=use_case, max_factor=max_factor,
                                 points=points)
        if out is not None:
            _write(out, ranking, fit, trade, front, fig_formats, targets)
    if as_json:
        print_json(_as_dict(ranking, fit, trade, front, top))
        return
    _print(ranking, top, fit, trade, front)
    if out is not None:
        console.print(f"written to [bold]{out}[/]")


def _as_dict(ranking: MeasureRanking, fit: TargetVariation | None, trade: TradeOff | None,
             front: ParetoFront | None, top: int | None = None) -> dict[str, Any]:
    out = ranking.to_dict(top)
    if fit is not None:
        out["how_much"] = fit.to_dict()
    if trade is not None:
        out["best_tradeoff"] = trade.to_dict()
    if front is not None:
        out["pareto_front"] = front.to_dict()["front"]
    return out


def _print(ranking: MeasureRanking, top: int, fit: TargetVariation | None, trade: TradeOff | None,
           front: ParetoFront | None) -> None:
    from rich.markup import escape
    from rich.table import Table

    names = ranking.use_case_names
    for case in ranking.sensitivities.use_cases:
        console.print(f"[bold]{case.describe()}[/]")
    for case_name, levers in ranking.levers.items():
        table = Table(title=f"levers for {case_name} (single parameters)")
        for column in ("#", "parameter", "direction", "net gain",
                       *(f"{n} eq.19 / exact [Hz]" for n in names)):
            table.add_column(column, justify="left" if column in ("parameter", "direction")
                             else "right")
        for rank, m in enumerate(levers[:top], start=1):
            table.add_row(str(rank), m.label, m.directions[0], f"{m.score:+.3f}",
                          *(f"{p:.3f} / {e:.3f}" for p, e in
                            zip(m.predicted_hz, m.exact_hz, strict=True)))
        console.print(table)
    table = Table(title="pairs (balanced gain t*; nominal size, largest factor "
                        f"{ranking.dataset.attrs['nominal_factor']:g})")
    for column in ("#", "measure", "t*", *(f"{n} eq.19 / exact [Hz]" for n in names),
                   "all wanted", "paper"):
        table.add_column(column, justify="left" if column in ("measure", "paper") else "right")
    for rank, m in enumerate(ranking.pairs[:top], start=1):
        table.add_row(str(rank), m.expression(3), f"{m.score:.4f}",
                      *(f"{p:.3f} / {e:.3f}" for p, e in zip(m.predicted_hz, m.exact_hz,
                                                            strict=True)),
                      "yes" if all(m.exact_wanted) else "no", m.stored_as)
    console.print(table)
    if fit is not None:
        # the answer, or "not reachable within bounds" with the closest values and the bound
        console.print(f"[bold]how much[/]: {escape(fit.summary()[0])}", highlight=False)
        for line in fit.summary()[1:]:
            console.print(f"  {escape(line)}", highlight=False)
    if trade is not None:
        console.print(f"[bold]best trade-off[/]: {trade.summary()[0]}")
        for line in trade.summary()[1:]:
            console.print(f"  {line}")
    if front is not None:
        console.print(f"[bold]Pareto front[/]: {'; '.join(front.summary())}")


def _write(out: Path, ranking: MeasureRanking, fit: TargetVariation | None, trade: TradeOff | None,
           front: ParetoFront | None, formats: tuple[str, ...],
           targets: dict[str, float]) -> None:
    from drivetrain.io import atomic_output_dir
    from drivetrain.plotting.conflict import conflict_map
    from drivetrain.plotting.pareto import pareto_figure

    with atomic_output_dir(out) as tmp:
        ranking.levers_table().to_csv(tmp / "levers.csv", index=False, float_format="%.6g",
                                      lineterminator="\n")
        ranking.pairs_table().to_csv(tmp / "pairs.csv", index=False, float_format="%.6g",
                                     lineterminator="\n")
        (tmp / "measures.json").write_text(json_text(_as_dict(ranking, fit, trade, front)),
                                           encoding="utf-8")
        if len(ranking.use_case_names) >= 2:
            write_figure(conflict_map(ranking.sensitivities, ranking.groups), tmp,
                         "conflict-map", formats)
        if fit is not None:
            fit.to_dataframe().to_csv(tmp / "how-much.csv", lineterminator="\n")
        if front is not None:
            front.front().to_csv(tmp / "pareto-front.csv", index=False, float_format="%.6g",
                                 lineterminator="\n")
            # points of the first two use cases (the axes of the figure)
            marks: dict[str, tuple[float, float]] = {}
            if trade is not None:
                marks["best trade-off"] = cast(_Pair, tuple(float(v) for v in
                                                           trade.dataset["achieved"].values[:2]))
            names = front.use_case_names[:2]
            point = (cast(_Pair, tuple(targets[n] for n in names))
                     if all(n in targets for n in names) else None)
            write_figure(pareto_figure(front, marks=marks, targets=point), tmp,
                         "pareto-front", formats)
