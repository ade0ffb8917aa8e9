"""Bounded memory: the recording is chosen (every sample, every n-th, events only) and sized
before the run; what is left out never changes the events or the gaits."""
import numpy as np
import pytest

from monopod import sim as S
from monopod.controllers.base import Targets
from monopod.controllers.xmp2 import XMP2Controller
from monopod.params import MODERATE, TABLE4_ROBOT

ROBOT = TABLE4_ROBOT


def _run(duration=1.5, **options):
    return S.simulate(ROBOT, MODERATE, XMP2Controller(ROBOT), S.flight_state(ROBOT, 0.33, 0.8),
                      duration, Targets(0.33, 0.8), options=S.SimOptions(**options))


def _array_mb(result):
    return sum(getattr(result, name).nbytes for name in result.ARRAYS) / 1e6


def test_decimated_and_event_only_recordings_keep_every_event_and_gait():
    full, every5, events = _run(), _run(record_every=5), _run(record="events")
    reference = [(e.t, e.kind) for e in full.events]
    for other in (every5, events):
        assert [(e.t, e.kind) for e in other.events] == reference
        assert [g.apex_height for g in other.gaits] == [g.apex_height for g in full.gaits]
    assert every5.stats["record_every"] == 5 and events.stats["record_every"] == 0
    assert len(full.t) / 5 < len(every5.t) < len(full.t) / 4
    # the event points alone: start, each event's reset point, the end
    assert len(events.t) <= len(full.events)
    assert np.all(np.diff(every5.t) >= 0.0)


def test_a_small_budget_decimates_and_the_recording_fits_it():
    budget = 0.5     # MB, for a 1.5 s run that records ~2 MB in full
    result = _run(record_budget_mb=budget)
    assert result.stats["record_every"] > 1
    assert _array_mb(result) < budget


def test_the_default_keeps_ten_minutes_under_1_GB():
    """Sized before the run, from the densest grid (10 kHz in contact): the default budget
    decimates a 600 s run so that its recording estimate stays below 1 GB, while a 5 s run
    keeps every sample."""
    options = S.SimOptions()
    bytes_per_sample = 8 * (8 + 4 + 11 + 5 + 2)
    densest = min(options.dt_flight, options.dt_contact)
    every = options.sample_stride(600.0, bytes_per_sample, densest)
    full = options.recording_estimate_mb(600.0, bytes_per_sample, densest)
    events = options.recording_estimate_mb(600.0, 0, densest)
    assert events + (full - events) / every < 1000.0
    assert options.sample_stride(5.0, bytes_per_sample, densest) == 1


@pytest.mark.parametrize("duration", [1e300, 1e9])
def test_a_duration_that_cannot_fit_is_refused_before_the_run(duration):
    with pytest.raises(ValueError, match="duration"):
        _run(duration=duration)


def test_an_explicit_stride_that_cannot_fit_is_refused():
    with pytest.raises(ValueError, match="record_every"):
        _run(duration=600.0, record_every=1)
