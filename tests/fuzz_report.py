"""`make fuzz`: the simulator's property-based fuzzing (tests/sim/test_fuzz.py; its inputs
and properties in tests/helpers/fuzzing.py) on 10 000 fresh random examples
(MONOPOD_FUZZ_EXAMPLES=N for another number), collecting what
fails instead of stopping at the first failure, then the counts by outcome (ok, fell,
stopped, bad input) and every example with a problem, as the `monopod simulate` command
that reproduces it (after Ctrl-C: of the examples run until then). Exit status 1 if any
example had a problem, 130 if interrupted.

    python tests/fuzz_report.py
"""
from __future__ import annotations

import os
import sys
import time
from collections import Counter
from pathlib import Path

os.environ.setdefault("MONOPOD_FUZZ_PROFILE", "fuzz")   # read when fuzzing is imported
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from hypothesis import given, settings

from tests.helpers import fuzzing

PROGRESS_EVERY = 500   # examples between two progress lines


def _with_progress(simulate_case):
    """simulate_case, printing a progress line every PROGRESS_EVERY examples."""
    started = time.perf_counter()

    def run(case):
        done = sum(fuzzing.outcomes.values())
        if done and done % PROGRESS_EVERY == 0:
            print(f"... {done} examples, {time.perf_counter() - started:.0f} s, "
                  f"{len(fuzzing.findings)} with problems", flush=True)
        return simulate_case(case)
    return run


def main() -> int:
    """Run the fuzzing property over the profile's examples and print the report (also
    after Ctrl-C, for the examples run until then)."""
    fuzzing.COLLECT = True
    fuzzing.simulate_case = _with_progress(fuzzing.simulate_case)
    run_property = settings(settings.get_profile(fuzzing.PROFILE))(
        given(fuzzing.cases())(fuzzing.check_case))
    started = time.perf_counter()
    interrupted = False
    try:
        run_property()
    except KeyboardInterrupt:
        interrupted = True
    total = sum(fuzzing.outcomes.values())
    print(f"{total} examples in {time.perf_counter() - started:.0f} s "
          f"(profile {fuzzing.PROFILE}{', interrupted' if interrupted else ''}); outcomes:")
    for outcome in (*fuzzing.OUTCOMES, "undocumented error"):
        print(f"  {outcome:<20} {fuzzing.outcomes[outcome]:>6}")
    kinds = Counter(problem.split(":")[0].split(" at ")[0].split(" by ")[0]
                    for _, _, problems in fuzzing.findings for problem in problems)
    print(f"{len(fuzzing.findings)} examples with problems" + (":" if kinds else ""))
    for kind, count in kinds.most_common():
        print(f"  {count:>6}  {kind}")
    for case, outcome, problems in fuzzing.findings:
        print(f"\nmonopod {' '.join(case.cli_args())}\n  outcome {outcome}")
        for problem in problems:
            print(f"  {problem}")
    return 130 if interrupted else (1 if fuzzing.findings else 0)


if __name__ == "__main__":
    sys.exit(main())
