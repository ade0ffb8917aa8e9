"""`monopod sweep` and `monopod sweep plot`: their options and what they run."""
from __future__ import annotations

import argparse
from pathlib import Path

from monopod.cli.common import (
    ExitCode,
    HelpFormatter,
    stopped_status,
    wrap,
)
from monopod.sweep.keys import EXTRA_KEYS, KIND_KEYS, KINDS, POINT_KEYS


def add_parser(sub) -> argparse.ArgumentParser:
    """The `sweep` command and its options."""
    swp = sub.add_parser(
        "sweep", help="run a study (a grid of points) on dask; 'sweep plot' maps its results",
        description=wrap(
            "Run every point of a study file not yet finished in --out, as tasks on "
            "dask.distributed (default: one worker process per core on this machine), and "
            "store one row per point in OUT/results.parquet as results arrive. A rerun of "
            "the same study skips the finished points; Ctrl-C keeps them. The folder records "
            "the study's hash (of its points and settings): another study is refused unless "
            "--overwrite. The study file (TOML) has [study] (name, kind = one of "
            f"{', '.join(KINDS)}, settings shared by every point such as duration or "
            "objective), [fixed] (values shared by every point), [grid] (lists whose "
            "Cartesian product gives the points) or [[points]] tables, and optionally "
            "[random]: samples, seed and per drawn key a law, e.g. kg = {dist = "
            "\"loguniform\", factor = [0.5, 2.0]} (uniform, loguniform: low, high or "
            "factor of the nominal; normal: sd or sd_factor, mean, low, high; scale_with = "
            "\"other key\"), drawn per sample and key from the seed (README, \"Random "
            "studies\"). Simulate points may also set robot_*, told_terrain and sensor_* "
            "(the sensor model).")
        + "\n\nkeys per kind:\n" + "\n".join(
            f"  {kind:<9} " + wrap(", ".join(keys), 76).replace("\n", "\n" + " " * 12)
            for kind, keys in KIND_KEYS.items())
        + "\n\nalso, for simulate:\n  " + wrap(", ".join(EXTRA_KEYS["simulate"]), 86)
        .replace("\n", "\n  ")
        + "\n\nkeys:\n" + "\n".join(
            f"  {key:<11} " + wrap(text, 75).replace("\n", "\n" + " " * 14)
            for key, text in POINT_KEYS.items())
        + "\n\nmaps: monopod sweep plot DIR --x xdot_des --y kg --metric speed_error_mps "
          "[--facet max_lambda]\n      [--hue controller] [--out map.png] "
          "(monopod sweep plot --help)\n\nExit status 0 when every point is stored (whatever "
          "its status), 2 for a bad study, an\nunusable --out or one that holds another "
          "study's results, 130 when interrupted, 143 when\nterminated (the finished points "
          "are kept; sweep.json says points_done and\ncomplete).",
        formatter_class=HelpFormatter)
    swp.add_argument("study", type=Path, metavar="STUDY.toml", help="the study file")
    swp.add_argument("--out", type=Path, required=True, metavar="DIR",
                     help="output folder (results.parquet, parts/, runs/, the study file and "
                          "sweep.json with the versions)")
    swp.add_argument("--workers", type=int, default=None, metavar="N",
                     help="worker processes of the local cluster; default: one per core")
    swp.add_argument("--scheduler", default=None, metavar="ADDRESS",
                     help="an existing dask scheduler, e.g. tcp://host:8786 (default: the "
                          "environment's DASK_SCHEDULER_ADDRESS, else a local cluster)")
    swp.add_argument("--keep-runs", action="store_true",
                     help="also keep every point's full result as DIR/runs/<key>.npz")
    swp.add_argument("--overwrite", action="store_true",
                     help="DIR holds another study's results: delete them (results.parquet, "
                          "parts/, runs/, the study file, sweep.json) and run this study")
    return swp


def run(args: argparse.Namespace) -> int:
    """`monopod sweep`: run a study file's parameter sweep into --out (resumable).

    Returns 0, or 130 when interrupted, 143 when terminated (the finished points are kept)."""
    from monopod.sweep import sweep  # dask, pandas: only when a sweep runs

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers = {args.workers} must be >= 1")
    study = args.study if args.integrator is None else with_integrator(args.study,
                                                                        args.integrator)
    try:
        sweep(study, out=args.out, workers=args.workers, scheduler=args.scheduler,
              keep_runs=args.keep_runs, overwrite=args.overwrite)
    except KeyboardInterrupt:   # the sweep kept every finished point and said so
        return stopped_status()
    return ExitCode.OK


def with_integrator(path: Path, integrator: str):
    """The study file at `path` with `integrator` for every point of a simulate study (in
    [fixed]: the points' keys then tell their results from another integrator's; a
    study of another kind is returned as its path, the command's default reaching its
    runs). ValueError when the study sets `integrator` itself."""
    import tomllib

    from monopod.sweep.spec import load_study
    study = load_study(path)     # the file's own errors first
    if study.kind != "simulate":
        return path
    data = tomllib.loads(Path(path).read_text())
    tables = [data.get("study", {}), data.get("fixed", {}), data.get("grid", {}),
              *data.get("points", [])]
    if any("integrator" in table for table in tables):
        raise ValueError(f"--integrator {integrator}: the study {path} sets integrator itself")
    data.setdefault("fixed", {})["integrator"] = integrator
    return data


def build_plot_parser() -> argparse.ArgumentParser:
    """`monopod sweep plot DIR ...`: a map of one metric over two inputs."""
    parser = argparse.ArgumentParser(
        prog="monopod sweep plot", formatter_class=HelpFormatter,
        description=wrap("Draw a heatmap of --metric over --x and --y from DIR/results.parquet, "
                          "one panel per value of --facet (columns) and --hue (rows); cells "
                          "average the points that differ in other inputs; points that fell, "
                          "stopped or raised have their own colours."))
    parser.add_argument("dir", type=Path, metavar="DIR", help="a sweep's output folder")
    parser.add_argument("--x", required=True, help="input column on the x axis, e.g. xdot_des")
    parser.add_argument("--y", required=True, help="input column on the y axis, e.g. kg")
    parser.add_argument("--metric", required=True, help="result column, e.g. speed_error_mps")
    parser.add_argument("--facet", default=None, help="input column: one panel per value")
    parser.add_argument("--hue", default=None, help="input column: one row of panels per value")
    parser.add_argument("--out", type=Path, default=None,
                        help="the PNG; default DIR/map_<metric>_<x>_<y>.png")
    parser.add_argument("--envelope", type=Path, default=None, metavar="FILE",
                        help="an OCP feasibility envelope table (envelope.parquet, as 'make "
                             "reproduce FIGS=envelope' writes into reproduction/): hatch the "
                             "cells whose set points lie outside it")
    return parser


def run_plot(args: argparse.Namespace) -> int:
    """`monopod sweep plot`: draw a metric of a finished sweep as a map and print its path.

    Returns 0."""
    from monopod.sweep import plots

    path = plots.plot_results(args.dir, x=args.x, y=args.y, metric=args.metric,
                              facet=args.facet, hue=args.hue, out=args.out,
                              envelope=args.envelope)
    print(f"map: {path}")
    return 0
