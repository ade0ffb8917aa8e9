"""Fig. 12's tracking acceptance judges the segments whose set point has a stride
(monopod.reproduce.fig12.judged_tight); a fall fails it wherever it happens."""
from monopod.reproduce.fig12 import judged_tight


def segment(apex_m, speed_mps, settled=4):
    return {"apex_error_m": apex_m, "speed_error_mps": speed_mps, "settle_gaits": settled}


def test_a_segment_without_a_stride_is_excused_not_judged():
    errors = {"a": segment(1e-4, 1e-3), "b": segment(2.7e-3, 0.137, settled=None)}
    assert judged_tight(errors, {"a": True, "b": True}, None) == (False, [])
    assert judged_tight(errors, {"a": True, "b": False}, None) == (True, ["b"])
    # a missed segment with a stride is not excused, and a fall is never excused
    assert judged_tight({**errors, "c": segment(3e-3, 1e-3)},
                        {"a": True, "b": False, "c": True}, None) == (False, ["b"])
    assert judged_tight(errors, {"a": True, "b": False}, 12.0) == (False, ["b"])
