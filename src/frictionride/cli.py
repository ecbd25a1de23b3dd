"""The ``frictionride`` command line.

Bad input exits with code 2 and one line on stderr naming the parameter, its value and what
is allowed; nothing is written in that case.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings
from pathlib import Path

from .errors import FolderNote, FrictionRideError, ParameterError

#: Convenience flags and the parameter key each one sets.
_FLAG_KEYS = {
    "speed_kmh": "run.speed_kmh",
    "static_friction_kn": "static_friction_kn",
    "seed": "irregularity.seed",
    "distance_m": "run.distance_m",
    "rms_mm": "irregularity.rms_mm",
    "profile": "irregularity.profile_path",
    "convolution": "run.convolution",
    "lead_in_m": "run.lead_in_m",
    "friction_law": "vehicle.friction_law",
    "contact_law": "contact.law",
}


def _add_parameter_flags(p: argparse.ArgumentParser, *, run_flags: bool = True) -> None:
    """The flags shared by every command that resolves a parameter set."""
    p.add_argument("--preset", default="paper", help="parameter preset (default: paper)")
    p.add_argument(
        "--set",
        dest="assignments",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="set any parameter key (repeatable); `frictionride keys` lists them",
    )
    p.add_argument("--speed-kmh", dest="speed_kmh", metavar="V", help="run.speed_kmh")
    if run_flags:
        p.add_argument(
            "--static-friction-kn",
            dest="static_friction_kn",
            metavar="F",
            help="static friction force mu_s*N in kN (sets the normal force)",
        )
        p.add_argument("--seed", metavar="S", help="irregularity.seed")
        p.add_argument("--distance-m", dest="distance_m", metavar="D", help="run.distance_m")
        p.add_argument("--rms-mm", dest="rms_mm", metavar="R", help="irregularity.rms_mm")
        p.add_argument(
            "--profile",
            metavar="FILE",
            help="measured profile, CSV or Parquet with columns x_m, r_m",
        )
        p.add_argument(
            "--convolution",
            metavar="METHOD",
            help="run.convolution: recursive (default), direct or full",
        )
        p.add_argument(
            "--no-friction",
            action="store_true",
            help="Ff = 0: the paper's no-damping reference (vehicle.friction=false)",
        )
        p.add_argument(
            "--friction-law",
            dest="friction_law",
            metavar="LAW",
            help="vehicle.friction_law: constant (the paper's), lenoir or stribeck",
        )
        p.add_argument(
            "--contact-law",
            dest="contact_law",
            metavar="LAW",
            help="contact.law: linear (the paper's) or hertz",
        )


def _overrides(args) -> dict:
    from .parameters import parse_assignment

    out: dict = {}
    for text in args.assignments:
        key, value = parse_assignment(text)
        out[key] = value
    for attr, key in _FLAG_KEYS.items():
        value = getattr(args, attr, None)
        if value is None:
            continue
        if key in out:
            raise ParameterError(key, value, f"given twice (as a flag and as --set {key}=...)")
        out[key] = value
    if getattr(args, "no_friction", False):
        if "vehicle.friction" in out:
            raise ParameterError(
                "vehicle.friction",
                "false",
                "given twice (--no-friction and --set vehicle.friction=...)",
            )
        out["vehicle.friction"] = False
    return out


def _check_out(path: str | None) -> Path | None:
    """A ``--out`` file that can be written, checked before any work."""
    if path is None:
        return None
    p = Path(path)
    if p.suffix.lower() not in (".parquet", ".pq"):
        raise ParameterError("--out", path, "must name a .parquet file")
    if p.exists() and p.is_dir():
        raise ParameterError("--out", path, "is a directory; name a .parquet file")
    from .storage import check_creatable

    check_creatable(p, "--out")
    return p


def _accelerated(column: str) -> bool:
    """A series column of an acceleration or a contact force (every car body output's,
    every wheel's on a vehicle with several)."""
    return (
        column in ("aw_ms2", "dq_n")
        or column.startswith("dq_n_")
        or (column.startswith("ac_") and column.endswith("_ms2"))
    )


def _cmd_simulate(args) -> int:
    from . import storage
    from .simulation import simulate

    out = _check_out(args.out)
    every = _positive_int("--every", args.every)
    run = simulate(args.preset, _overrides(args), series=out is not None)
    if out is not None:
        # The accelerations, and dQ = -(Mc ac + Mw aw) with them, reach far above the kept
        # samples' Nyquist frequency (the jumps at every stick-slip switch, the wheel on its
        # contact spring): plain slicing would fold that into their spectra. They are
        # low-passed first (zero phase, so sample k still sits at step k N; one linear filter
        # for the three keeps dQ's identity). Every other column is a state of the model
        # picked as it is: v_rel = 0 in stick, the friction force within its limits, the
        # stick flag a flag, the identities between them kept.
        filtered = [c for c in run.series.columns if _accelerated(c)] if every > 1 else []
        series = run.series.iloc[::every].reset_index(drop=True)
        if filtered:
            from scipy.signal import resample_poly

            for column in filtered:
                # Kaiser-windowed FIR of 20 N + 1 taps, cut at the new Nyquist frequency;
                # the signal continued by its end values rather than by zeros
                series[column] = resample_poly(
                    run.series[column].to_numpy(), 1, every, padtype="line"
                )
        storage.write_table(
            series,
            out,
            {
                "kind": "run_series",
                "every": every,
                "decimation": {
                    "filtered_columns": filtered,
                    "picked_columns": [c for c in series.columns if c not in filtered],
                    "filter": "scipy.signal.resample_poly(x, 1, every, padtype='line'): Kaiser "
                    "window (beta 5), 20 every + 1 taps, zero phase"
                    if filtered
                    else None,
                },
                "parameters": run.parameters.to_dict(),
                "summary": run.summary,
            },
        )
        run.summary["out"] = str(out)
    print(storage.to_json(run.summary))
    return 0


def _cmd_green(args) -> int:
    from . import storage
    from .simulation import green_function

    out = _check_out(args.out)
    overrides = _overrides(args)
    frame = green_function(args.preset, overrides)
    summary = dict(frame.attrs["summary"])
    if out is not None:
        storage.write_table(frame, out, {"kind": "green_function", "summary": summary})
        summary["out"] = str(out)
    print(storage.to_json(summary))
    return 0


def _positive_int(flag: str, value) -> int | None:
    if value is None:
        return None
    try:
        n = int(value)
    except ValueError:
        raise ParameterError(flag, value, "must be an integer >= 1") from None
    if n < 1:
        raise ParameterError(flag, value, "must be an integer >= 1")
    return n


def _cmd_sweep(args) -> int:
    from . import spec as spec_mod
    from .folder import SPEC_FILE, verify_plain
    from .sweep import run_sweep

    if args.repair is not None:
        if args.spec is not None or args.out is not None:
            raise ParameterError(
                "--repair",
                args.repair,
                "takes the folder's own spec: give no SPEC.toml and no --out with it",
            )
        out = _sweep_dir(args.repair, "--repair")
        try:
            verify_plain(out, SPEC_FILE)
        except ParameterError as exc:
            raise ParameterError(
                "--repair",
                args.repair,
                f"{exc.allowed}; --repair takes the folder's own spec, so rerun the sweep "
                f"with its spec file instead (frictionride sweep SPEC.toml --out {out}), "
                f"which sets the damaged {SPEC_FILE} aside",
            ) from None
        spec = spec_mod.load(out / SPEC_FILE)
    elif args.spec is None:
        raise ParameterError(
            "SPEC.toml", "", "is needed: the sweep's spec file (or --repair DIR to mend a folder)"
        )
    else:
        spec = spec_mod.load(args.spec)
        out = Path(args.out) if args.out else Path("results") / spec.name
    jobs = _positive_int("--jobs", args.jobs)
    max_runs = _positive_int("--max-runs", args.max_runs)
    budget = _positive_int("--budget-runs", args.budget_runs)
    target = None
    if args.target_ci_kn is not None:
        try:
            target = float(args.target_ci_kn)
        except ValueError:
            target = math.nan
        if not (math.isfinite(target) and target > 0.0):
            raise ParameterError("--target-ci-kn", args.target_ci_kn, "must be a number > 0 (kN)")
    if args.scheduler and args.backend != "dask":
        raise ParameterError("--scheduler", args.scheduler, "needs --backend dask")
    try:
        report = run_sweep(
            spec,
            out,
            jobs=jobs,
            backend=args.backend,
            scheduler=args.scheduler,
            overwrite=args.overwrite,
            progress=not args.quiet,
            target_ci_kn=target,
            budget_runs=budget,
            **({"max_runs": max_runs} if max_runs else {}),
        )
    except KeyboardInterrupt:
        print(
            f"frictionride: interrupted; finished groups are kept in {out}/runs, "
            "run the same command again to resume",
            file=sys.stderr,
        )
        return 130
    print(json.dumps(report.as_dict()))
    return 0


def _cmd_aggregate(args) -> int:
    from .aggregate import write_aggregates
    from .sweep import load_axes

    directory = _sweep_dir(args.directory)
    paths = write_aggregates(directory, load_axes(directory))
    print(json.dumps({k: str(v) for k, v in paths.items()}))
    return 0


def _cmd_report(args) -> int:
    from . import report

    directory = _sweep_dir(args.directory)
    doc = report.build_report(directory, within_pct=args.within_pct, speeds_kmh=args.speeds)
    written = report.write_report(directory, doc)
    print(report.report_json(doc, written) if args.json else report.markdown_text(doc).rstrip("\n"))
    return 0


def _sweep_dir(path: str, name: str = "DIR") -> Path:
    from .folder import SPEC_FILE

    d = Path(path)
    if not (d / SPEC_FILE).is_file():
        raise ParameterError(name, path, f"is not a sweep folder (no {SPEC_FILE})")
    return d


def _cmd_plot(args) -> int:
    from .sweep import SPEC_FILE

    target = Path(args.target)
    if (target / SPEC_FILE).is_file():
        from .folder import require_clean
        from .plotting import plot_sweep
        from .sweep import load_axes

        require_clean(target)  # a damaged or duplicated group file is refused, naming it
        files = plot_sweep(target, args.out, axes=load_axes(target))
    elif target.is_file() and target.suffix.lower() in (".parquet", ".pq"):
        from .figures import plot_run

        files = plot_run(target, args.out)  # ParameterError unless a run series
    else:
        raise ParameterError(
            "TARGET",
            args.target,
            f"must be a sweep folder (with {SPEC_FILE}) or a run series "
            "written by `frictionride simulate --out` (.parquet)",
        )
    print(json.dumps({"written": [str(f) for f in files]}))
    return 0


def _cmd_keys(args) -> int:
    from .parameters import describe_keys, keys_table

    print(json.dumps(keys_table()) if args.json else describe_keys())
    return 0


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(
        prog="frictionride",
        description="Friction-damped wagon on a Green's-function track: stick-slip ride quality.",
    )
    parser.add_argument("--version", action="version", version=f"frictionride {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="one run; prints its summary as JSON")
    _add_parameter_flags(p)
    p.add_argument("--out", metavar="FILE.parquet", help="write the series as Parquet")
    p.add_argument(
        "--every",
        default="1",
        metavar="N",
        help="keep every N-th step in --out; ac_ms2, aw_ms2 and dq_n through an "
        "anti-alias filter, the other columns as sampled",
    )
    p.add_argument(
        "--lead-in-m",
        dest="lead_in_m",
        metavar="M",
        help="run.lead_in_m: distance before the evaluated section, or auto",
    )
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser(
        "green", help="the track's moving-frame Green's function at the contact point"
    )
    _add_parameter_flags(p, run_flags=False)
    p.add_argument("--out", metavar="FILE.parquet", help="write t_s, g_m_per_ns as Parquet")
    p.set_defaults(func=_cmd_green)

    p = sub.add_parser("sweep", help="run a grid of runs from a TOML spec into a folder")
    p.add_argument("spec", metavar="SPEC.toml", nargs="?")
    p.add_argument("--out", metavar="DIR", help="result folder (default: results/NAME)")
    p.add_argument(
        "--repair",
        metavar="DIR",
        help="mend the sweep folder DIR with its own spec: damaged or missing groups "
        "recomputed, stray copies set aside (a plain rerun does the same)",
    )
    p.add_argument(
        "--jobs",
        metavar="N",
        help="threads (processes with --backend loky or dask; default: all cores)",
    )
    p.add_argument(
        "--max-runs",
        dest="max_runs",
        metavar="N",
        help="refuse a grid of more runs than N (default: 1000000)",
    )
    p.add_argument(
        "--target-ci-kn",
        dest="target_ci_kn",
        metavar="W",
        help="run adaptively, in rounds, until every speed's optimum has a confidence "
        "half-width of at most W kN (the spec's [adaptive] table, its target set to W)",
    )
    p.add_argument(
        "--budget-runs",
        dest="budget_runs",
        metavar="N",
        help="an adaptive sweep takes at most N runs in all: it stops before a round that "
        "would pass them (the [adaptive] table's budget_runs)",
    )
    p.add_argument(
        "--backend",
        choices=("threads", "serial", "loky", "dask"),
        default="threads",
        help="threads: one pool of threads over every group's lanes (default); "
        "serial: one thread; loky: local processes; dask: a Dask cluster",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="with --backend dask: the scheduler (default: a local cluster)",
    )
    p.add_argument(
        "--overwrite", action="store_true", help="replace the results of a different spec in DIR"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("aggregate", help="(re)write surface.parquet and optimum.parquet of a sweep")
    p.add_argument("directory", metavar="DIR")
    p.set_defaults(func=_cmd_aggregate)

    p = sub.add_parser(
        "report",
        help="the friction that rides best at each speed, with its "
        "confidence interval, and the robust window; writes "
        "DIR/report.md and DIR/report.html",
    )
    p.add_argument("directory", metavar="DIR")
    p.add_argument(
        "--within-pct",
        dest="within_pct",
        default="5",
        metavar="P",
        help="near-optimal: within P %% of the minimum (default: 5)",
    )
    p.add_argument(
        "--speeds",
        metavar="LO:HI",
        help="the speeds (km/h) the robust window must hold at (default: all)",
    )
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser(
        "plot",
        help="write the PNG figures of a sweep folder or of one run's "
        "series (frictionride simulate --out)",
    )
    p.add_argument("target", metavar="TARGET", help="sweep folder, or RUN.parquet")
    p.add_argument(
        "--out",
        metavar="FOLDER",
        help="where to write (default: DIR/plots, or RUN_plots/ beside RUN.parquet)",
    )
    p.set_defaults(func=_cmd_plot)

    p = sub.add_parser("keys", help="list every parameter key: unit, paper value, allowed values")
    p.add_argument("--json", action="store_true", help="print them as a JSON list of objects")
    p.set_defaults(func=_cmd_keys)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", FolderNote)
            shown = warnings.showwarning

            def show(message, category, *rest, **kw):
                if issubclass(category, FolderNote):
                    print(f"frictionride: {message}", file=sys.stderr)
                else:
                    shown(message, category, *rest, **kw)

            warnings.showwarning = show
            return args.func(args)
    except FrictionRideError as exc:
        print(f"frictionride: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("frictionride: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`frictionride keys | head`): what it read was complete; point
        # stdout at nothing so that Python's exit flush does not raise again
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
