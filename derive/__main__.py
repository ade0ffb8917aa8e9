"""`python -m derive` rewrites generated/; `python -m derive verify` prints the verification table.

Both run with PYTHONHASHSEED=0 (the process re-executes itself if needed) so that SymPy's
few hash-ordered operations, and hence generated/, are the same on every run.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import time


def _ensure_fixed_hash_seed() -> None:
    if os.environ.get("PYTHONHASHSEED") != "0":
        env = dict(os.environ, PYTHONHASHSEED="0")
        os.execve(sys.executable, [sys.executable, "-m", "derive", *sys.argv[1:]], env)


def main(argv: list[str]) -> int:
    """Parse `argv` and run the command; returns the exit code (derive.verify's policy)."""
    parser = argparse.ArgumentParser(
        prog="python -m derive",
        description="Derive the monopod models with SymPy and write generated/ (only if every "
                    "check passes); `verify` re-derives in memory and prints the verification "
                    "table.")
    parser.add_argument("command", nargs="?", choices=["verify"],
                        help="verify: exit 0 ok, 1 an item differs from the paper, "
                             "2 generated/ stale, 3 both")
    args = parser.parse_args(argv)

    # Imported here, not at the top: SymPy (≈1 s) is loaded only after the process has
    # re-executed itself with PYTHONHASHSEED=0 (and not at all for --help).
    from derive import emit, verify

    if args.command == "verify":
        return verify.main()
    start = time.perf_counter()
    sections = emit.derive_sections()
    manifest = emit.write(sections)
    print(verify.format_table(sections))
    print(f"wrote {emit.GENERATED} ({len(manifest['functions'])} functions) "
          f"in {time.perf_counter() - start:.1f} s")
    return 0


def _stop(signum, frame) -> None:
    """SIGTERM stops as Ctrl-C does: KeyboardInterrupt, the signal remembered."""
    _stop.signum = signum
    raise KeyboardInterrupt


_stop.signum = signal.SIGINT


def run_stoppable(argv: list[str]) -> int:
    """`main(argv)`, stopped in order by SIGINT (exit status 130) or SIGTERM (143):
    generated/ is replaced whole or not at all (emit.write), so a stop leaves it as it was."""
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_IGN:
        signal.signal(signal.SIGTERM, _stop)
    try:
        status = main(argv)
    except KeyboardInterrupt:
        status = 128 + int(_stop.signum)
        print("python -m derive: interrupted; generated/ is unchanged", file=sys.stderr)
    for signum in (signal.SIGINT, signal.SIGTERM):   # the status is decided: exit with it
        signal.signal(signum, signal.SIG_IGN)
    return status


if __name__ == "__main__":
    _ensure_fixed_hash_seed()
    sys.exit(run_stoppable(sys.argv[1:]))
