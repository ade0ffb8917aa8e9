"""Runs the paper's reproductions and writes reproduction/.

Each figure module in FIGURES exposes `run(out_dir: Path) -> FigureResult`. The runner
merges the figure's numbers into reproduction/summary.json under its key, keeps its report
rows in reproduction/rows/<key>.json and re-renders reproduction/REPORT.md from all of them,
so a subset (`make reproduce FIGS="fig4 fig6"`) updates only its own entries.
"""
from __future__ import annotations

import importlib
import json
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from monopod import stopping


def _default_out_dir() -> Path:
    """The source tree's reproduction/ in a checkout, else ./reproduction (installed wheel)."""
    root = Path(__file__).resolve().parents[2]
    return (root if (root / "pyproject.toml").exists() else Path.cwd()) / "reproduction"


REPRODUCTION_DIR = _default_out_dir()

# key -> module; each module adds its own line here.
FIGURES: dict[str, str] = {
    "fig2": "monopod.reproduce.fig2",
    "fig4": "monopod.reproduce.fig4",
    "fig6": "monopod.reproduce.fig6",
    "fig7": "monopod.reproduce.fig7",
    "fig10": "monopod.reproduce.fig10",
    "fig11": "monopod.reproduce.fig11",
    "fig12": "monopod.reproduce.fig12",
    "fig13": "monopod.reproduce.fig13",
    "ocp": "monopod.reproduce.ocp",
    "ocp_transition": "monopod.reproduce.ocp_transition",
    "stability": "monopod.reproduce.stability",
    "envelope": "monopod.reproduce.envelope",
    "map_xmp2": "monopod.reproduce.map_xmp2",
    "map_xmp2_quick": "monopod.reproduce.map_xmp2_quick",
    "map_xmp2_ablation": "monopod.reproduce.map_xmp2_ablation",
    "robustness": "monopod.reproduce.robustness",
    "codesign": "monopod.reproduce.codesign",
}
"""In running order: the maps judge their points by the envelope that runs before them."""


@dataclass(frozen=True, kw_only=True)
class ReportRow:
    """One paper claim beside our result, with a word on any difference."""

    claim: str
    ours: str
    comment: str


WALL_TIMES = "wall_times.json"
"""The record, in the reproduction folder, of the map_xmp2 and robustness sweeps' wall
times measured one after the other on given commits and integrators (before and after a
speed change): {"date", "load", "workers", "runs": [{"label", "commit", "integrator",
"<key>": {"wall_s"}}]}. Kept by hand, not regenerated: a reproduction reads it."""


def wall_times(key: str, out_dir: Path) -> str:
    """A sentence on the wall times of `key`'s sweep in out_dir/WALL_TIMES ('' without a
    record or without `key` in it)."""
    path = Path(out_dir) / WALL_TIMES
    if not path.is_file():
        return ""
    record = json.loads(path.read_text())
    runs = [run for run in record["runs"] if key in run]
    if not runs:
        return ""
    return (f" Wall time of the same sweep measured one after the other on {record['date']} "
            f"({record['workers']} worker processes, load average {record['load']}; "
            f"{WALL_TIMES}): "
            + "; ".join(f"{run['label']} (commit {run['commit']}, {run['integrator']}) "
                        f"{run[key]['wall_s']:g} s" for run in runs) + ".")


@dataclass(frozen=True, kw_only=True)
class FigureResult:
    """What a reproduction returns: summary.json numbers, report rows, a discussion."""

    key: str
    summary: dict
    rows: list[ReportRow]
    discussion: str = ""
    figures: list[str] = field(default_factory=list)  # PNG file names written to out_dir


def run(keys: list[str] | None = None, out_dir: Path = REPRODUCTION_DIR) -> list[FigureResult]:
    """Run the named reproductions (all when keys is empty), in FIGURES' order, and update
    out_dir.

    summary.json says whether the last run finished: "complete" true, or false with
    "stage" {"interrupted_in": the key being run, "done": the keys it finished}; the
    interrupted key keeps its previous entry. Ctrl-C or SIGTERM (KeyboardInterrupt, also
    when a simulation inside a key was interrupted) is raised again after that is written.
    """
    keys = list(keys or FIGURES)
    unknown = [k for k in keys if k not in FIGURES]
    if unknown:
        raise ValueError(f"unknown figure(s) {unknown}; valid: {sorted(FIGURES)}")
    keys.sort(key=list(FIGURES).index)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "rows").mkdir(exist_ok=True)
    summary_path = out_dir / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    results = []
    from tqdm import tqdm  # only when a bar is drawn: `monopod --help` skips it
    bar = tqdm(keys, unit="key", file=sys.stderr, disable=not sys.stderr.isatty(),
               bar_format="{desc} {n}/{total} keys |{bar}| {elapsed} elapsed, ETA {remaining}")
    key = keys[0]
    try:
        for key in bar:
            bar.set_description(key)
            _write_summary(summary_path, summary, complete=False,
                           stage={"interrupted_in": key, "done": [r.key for r in results]})
            started = time.perf_counter()
            result = importlib.import_module(FIGURES[key]).run(out_dir)
            stopping.check()   # a simulation of the key was interrupted: the key is not done
            print(f"{key}: done in {time.perf_counter() - started:.1f} s", flush=True)
            summary[key] = result.summary
            (out_dir / "rows" / f"{key}.json").write_text(json.dumps(
                {"rows": [asdict(r) for r in result.rows], "discussion": result.discussion,
                 "figures": result.figures}, indent=2) + "\n")
            results.append(result)
        stopping.finish()
    except KeyboardInterrupt:
        _write_summary(summary_path, summary, complete=False,
                       stage={"interrupted_in": key, "done": [r.key for r in results]})
        print(f"reproduce: interrupted in {key}; summary.json keeps the keys done "
              f"({', '.join(r.key for r in results) or 'none'}) and says \"complete\": "
              "false", file=sys.stderr, flush=True)
        raise
    finally:
        bar.close()
    _write_summary(summary_path, summary, complete=True, stage=None)
    write_report(out_dir)
    return results


def _write_summary(path: Path, summary: dict, *, complete: bool, stage: dict | None) -> None:
    """summary.json: the keys' entries, "complete" and (when not complete) "stage";
    written to a temporary name, then renamed."""
    document = {k: v for k, v in summary.items() if k not in ("complete", "stage")}
    document["complete"] = complete
    if stage is not None:
        document["stage"] = stage
    temporary = path.with_name(f".{path.name}.tmp")
    temporary.write_text(json.dumps(document, indent=2, sort_keys=True) + "\n")
    temporary.replace(path)


def _cell(text: str) -> str:
    """A Markdown table cell: pipes escaped, line breaks as <br>."""
    return str(text).replace("|", "\\|").replace("\n", "<br>")


def write_report(out_dir: Path) -> None:
    """Render REPORT.md from every rows/<key>.json present, in FIGURES order."""
    lines = ["# Reproduction report", "",
             "Generated by `make reproduce` from reproduction/rows/*.json; numbers are in "
             "summary.json. Each row puts the paper's claim beside our result.", ""]
    for key in FIGURES:
        path = out_dir / "rows" / f"{key}.json"
        if not path.exists():
            continue
        data = json.loads(path.read_text())
        lines += [f"## {key}", ""]
        lines += [f"![{key}]({name})" for name in data.get("figures", [])]
        lines += ["", "| paper's claim | ours | comment |", "|---|---|---|"]
        lines += ["| " + " | ".join(_cell(r[c]) for c in ("claim", "ours", "comment")) + " |"
                  for r in data["rows"]]
        if data.get("discussion"):
            lines += ["", data["discussion"]]
        lines.append("")
    (out_dir / "REPORT.md").write_text("\n".join(lines))
