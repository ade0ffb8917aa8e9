"""SimResult.to_csv writes the three files its docstring and the README name, with the
columns they list."""
import csv
from dataclasses import fields
from pathlib import Path

from monopod import params, studies
from monopod.results import CSV_COLUMNS, EVENT_CSV_COLUMNS, GaitSummary, SimResult

README = Path(__file__).resolve().parents[1] / "README.md"


def _header_and_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    with path.open(newline="") as f:
        header, *rows = list(csv.reader(f))
    return header, rows


def test_to_csv_writes_the_three_documented_files(tmp_path):
    result = studies.closed_loop("raibert", params.STIFF, h_des=0.33, xdot_des=0.8,
                                 duration=0.6).result
    written = result.to_csv(tmp_path / "run.csv")
    assert [p.name for p in written] == ["run.csv", "run_events.csv", "run_gaits.csv"]
    series, events, gaits = (_header_and_rows(p) for p in written)
    assert series[0] == list(CSV_COLUMNS) and len(series[1]) == len(result.t)
    assert events[0] == list(EVENT_CSV_COLUMNS) and len(events[1]) == len(result.events)
    assert gaits[0] == [f.name for f in fields(GaitSummary)]
    assert len(gaits[1]) == len(result.gaits)
    assert float(series[1][-1][0]) == result.t[-1]


def test_the_docstring_and_the_readme_name_every_file_and_column():
    doc = " ".join(SimResult.to_csv.__doc__.split())
    for column in (*CSV_COLUMNS, *EVENT_CSV_COLUMNS):
        assert column in doc, column
    assert "<stem>_events.csv" in doc and "<stem>_gaits.csv" in doc and "GaitSummary" in doc
    readme = " ".join(README.read_text().split())
    for name in ("run.csv", "run_events.csv", "run_gaits.csv", "CSV_COLUMNS", "GaitSummary"):
        assert name in readme, name
