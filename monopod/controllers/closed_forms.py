"""The generated closed forms of the controllers, called with floats.

The x-MP-II and MP formulas are derived in derive/xmp2.py and derive/mp.py and emitted into
generated/ (see docs/ARCHITECTURE.md); this module only loads them through
monopod.functions and evaluates them numerically. Nothing is re-typed here.
"""
from __future__ import annotations

import casadi as ca

from monopod import functions

_GENERATED = functions.PerThread()


def generated(name: str) -> ca.Function:
    """The generated CasADi Function `name` (loaded once per thread: functions.PerThread)."""
    return _GENERATED.get(name, lambda: functions.load(name))


def input_names(name: str) -> list[str]:
    """Input names of a generated Function, in order."""
    f = generated(name)
    return [f.name_in(i) for i in range(f.n_in())]


def call(name: str, **inputs: float) -> dict[str, float]:
    """Evaluate a generated Function on named scalar inputs.

    Parameters
    ----------
    name : str
        The generated function (generated/manifest.json).
    **inputs : float
        Every input by its name (units in the function's doc in the manifest).

    Returns
    -------
    dict
        Its outputs by name, as floats.
    """
    f = generated(name)
    missing = set(input_names(name)) - set(inputs)
    if missing:
        raise ValueError(f"{name}: missing inputs {sorted(missing)}")
    out = f.call({key: inputs[key] for key in input_names(name)})
    return {key: float(value) for key, value in out.items()}
