"""Running a command on hostile input: its exit status and what it says (tests/cli)."""
from __future__ import annotations

from monopod import cli


def refused(argv: list[str], capsys, code: int = 2) -> str:
    """The stderr of `monopod ARGV`, which must exit with `code` (2: bad input; argparse's
    own errors exit through SystemExit); no traceback."""
    capsys.readouterr()
    try:
        status = cli.main(argv)
    except SystemExit as exc:
        status = exc.code
    captured = capsys.readouterr()
    assert status == code, (status, captured.err)
    assert "Traceback" not in captured.err
    return captured.err
