"""The README's command-line documentation follows the code: its "Exit codes" table (and
the simulation guide's) is exactly the one made from the ExitCode enum, and its command
table lists every command."""
from pathlib import Path

from monopod import cli
from monopod.cli.common import EXIT_MEANINGS, ExitCode, exit_code_table

README = Path(__file__).resolve().parents[2] / "README.md"
SIMULATION_GUIDE = Path(__file__).resolve().parents[2] / "docs" / "guide" / "simulation.md"
REGENERATE = ("python -c 'from monopod.cli.common import exit_code_table; "
              "print(exit_code_table())'")


def _section_table(text: str, heading: str) -> str:
    """The Markdown table (its '|' lines) that first follows `heading`."""
    lines = text.split(heading, 1)[1].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    end = next((i for i in range(start, len(lines)) if not lines[i].startswith("|")),
               len(lines))
    return "\n".join(lines[start:end]) + "\n"


def test_the_exit_code_table_is_the_enum_s():
    table = _section_table(README.read_text(), "### Exit codes")
    assert table == exit_code_table(), f"README.md's exit codes are stale: {REGENERATE}"
    guide = _section_table(SIMULATION_GUIDE.read_text(), "### Exit codes")
    assert guide == exit_code_table(), f"the simulation guide's exit codes are stale: {REGENERATE}"


def test_the_table_has_one_row_per_exit_code():
    rows = exit_code_table().splitlines()[2:]
    assert [int(row.split("|")[1]) for row in rows] == [int(code) for code in ExitCode]
    assert set(EXIT_MEANINGS) == set(ExitCode)
    assert all(EXIT_MEANINGS[code] in row for code, row in zip(ExitCode, rows, strict=True))


def test_the_command_table_lists_every_command():
    table = _section_table(README.read_text(), "## Commands")
    for command in (*cli.COMMANDS, "sweep"):
        assert f"| `monopod {command}" in table, command
