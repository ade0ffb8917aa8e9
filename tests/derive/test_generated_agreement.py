"""Numerical agreement, at seeded random points, of the SymPy expressions, the serialized
.casadi Functions and the compiled C (through monopod.functions), for every generated
function; and the compiled derivatives equal the serialized Functions' derivatives."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from derive import emit
from monopod import functions
from monopod.params import TABLE4_ROBOT


def _reference(value, values):
    """High-precision evaluation of a SymPy output by substitution (NaN if not real, or if
    a root inside takes a negative number: a real function is undefined there, even where
    complex arithmetic happens to end on a real number)."""
    matrix = value if isinstance(value, sp.MatrixBase) else sp.Matrix([[value]])
    subs = {s: sp.Float(v, 30) for s, v in values.items()}
    out = np.empty(matrix.shape)
    for i in range(matrix.shape[0]):
        for j in range(matrix.shape[1]):
            entry = matrix[i, j]
            roots = [p.base for p in entry.atoms(sp.Pow) if not p.exp.is_integer]
            try:
                if any(complex(sp.N(b.xreplace(subs), 20)).real < 0 for b in roots):
                    raise ValueError("a root of a negative number")
                z = complex(sp.N(entry.xreplace(subs), 20))
            except (TypeError, ValueError):  # not real somewhere inside (e.g. Max of complex)
                z = complex(np.nan)
            out[i, j] = z.real if abs(z.imag) <= 1e-15 * (1 + abs(z.real)) else np.nan
    return out


@pytest.fixture(scope="module")
def specs(all_sections):
    return [spec for s in all_sections for spec in s.functions]


def test_manifest_lists_every_derived_function(specs):
    assert sorted(functions.manifest()["functions"]) == sorted(s.name for s in specs)


def test_sympy_serialized_and_compiled_agree(specs):
    rng = np.random.default_rng(7)
    checked = 0
    for spec in specs:
        if spec.compose is not None:  # a numerical scheme: tests/derive/test_robust_generated.py
            continue
        serialized, compiled = functions.load_serialized(spec.name), functions.load(spec.name)
        for _ in range(3):
            values, arrays = emit.sample_inputs(spec, rng)
            with np.errstate(all="ignore"):
                a = [o.full() for o in serialized.call(arrays)]
                b = [o.full() for o in compiled.call(arrays)]
            for (name, value), x, y in zip(spec.outputs, a, b, strict=True):
                ref = _reference(value, values)
                real = np.isfinite(ref)  # where the expression is undefined, no value is right
                assert np.allclose(x[real], ref[real], rtol=1e-9, atol=1e-9), (
                    spec.name, name, x, ref)
                assert np.allclose(y, x, rtol=1e-13, atol=1e-13, equal_nan=True), (spec.name, name)
                checked += int(np.isfinite(ref).sum())
    assert checked > 100


def test_named_inputs_and_outputs_match_the_manifest(specs):
    for spec in specs:
        f, entry = functions.load(spec.name), functions.manifest()["functions"][spec.name]
        assert f.name_in() == [i["name"] for i in entry["inputs"]] == [n for n, _ in spec.inputs]
        assert f.name_out() == [o["name"] for o in entry["outputs"]] == [n for n, _ in spec.outputs]
        for i, io in enumerate(entry["inputs"]):
            assert [f.size1_in(i), f.size2_in(i)] == io["shape"]


@pytest.mark.parametrize("name", ["dm_terms", "dm_residual", "sm_stance", "viscoplastic_force"])
def test_compiled_jacobian_and_directional_derivatives_equal_serialized(name):
    """casadi.external finds jac_/fwd1_/adj1_ in the library; inside an MX graph (as in an
    IDAS DAE) their Jacobians equal those of the serialized Function."""
    compiled, serialized = functions.load(name), functions.load_serialized(name)
    assert compiled.class_name() == "External"
    rng = np.random.default_rng(8)
    args = [ca.MX.sym(compiled.name_in(i), compiled.sparsity_in(i)) for i in range(compiled.n_in())]
    x = ca.vertcat(*[ca.vec(a) for a in args])
    jac_c = ca.Function("jc", args,
                        [ca.jacobian(ca.vertcat(*[ca.vec(o) for o in compiled.call(args)]), x)])
    jac_s = ca.Function("js", args,
                        [ca.jacobian(ca.vertcat(*[ca.vec(o) for o in serialized.call(args)]), x)])
    for _ in range(3):
        point = [rng.uniform(0.5, 1.5, size=(compiled.size1_in(i), compiled.size2_in(i)))
                 for i in range(compiled.n_in())]
        if name == "viscoplastic_force":
            point[0] = point[0] * 0 + 0.01  # in contact: y_g > y_e
            point[2] = point[2] * 0
        jc, js = jac_c.call(point)[0].full(), jac_s.call(point)[0].full()
        assert np.isfinite(js).all() and np.abs(js).max() > 0
        assert np.allclose(jc, js, rtol=1e-12, atol=1e-12)
    # the derivative functions come from the library (generated code, not finite differences)
    for prefix in ("jac_", "fwd1_", "adj1_"):
        assert ca.external(prefix + name, str(functions.library_path())).class_name() == "External"
    assert compiled.jacobian().class_name() == "External"


def test_an_idas_dae_on_the_compiled_residual_runs():
    """IDAS integrates H q̈ + V − T = 0 (q̈ algebraic) built from the compiled dm_residual."""
    res = functions.load("dm_residual")
    p = ca.DM(TABLE4_ROBOT.vector())
    x, z = ca.MX.sym("x", 8), ca.MX.sym("z", 4)
    dae = {"x": x, "z": z, "ode": ca.vertcat(x[4:], z), "alg": res(x[:4], x[4:], z, 0, 0, 0, p)}
    x0 = np.array([0.28, 0.1, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    terms = functions.load("dm_terms")
    H, V = (m.full() for m in terms(x0[:4], x0[4:], p))
    z0 = np.linalg.solve(H, -V.ravel())
    F = ca.integrator("F", "idas", dae, 0.0, 0.05,
                      {"calc_ic": False, "suppress_algebraic": True, "step0": 1e-6,
                       "init_xdot": list(np.concatenate([x0[4:], z0])),
                       "abstol": 1e-10, "reltol": 1e-10})
    out = F(x0=x0, z0=z0)
    assert np.isfinite(out["xf"].full()).all()
    # no external force: the system CoM is ballistic, whatever the leg spring does
    com0 = functions.load("dm_points")(x0[:4], x0[4:], p)[2].full().ravel()
    xf = out["xf"].full().ravel()
    com = functions.load("dm_points")(xf[:4], xf[4:], p)[2].full().ravel()
    assert np.ptp([x0[0], xf[0]]) > 1e-3  # the leg length did change
    assert com == pytest.approx([com0[0], com0[1] - 0.5 * 9.81 * 0.05**2], abs=1e-8)


def test_every_manifest_symbol_is_in_the_library():
    library = str(functions.library_path())
    for name, entry in functions.manifest()["functions"].items():
        assert entry["c_symbols"][0] == name
        for symbol in entry["c_symbols"]:
            assert ca.external(symbol, library).class_name() == "External", symbol


def test_forward_sensitivity_through_an_integrator_uses_compiled_second_derivatives():
    """d x(T)/d T of a time-scaled CVODES integrator on the compiled dm_terms (this needs
    fwd1_fwd1_/jac_fwd1_ from the library) equals the serialized result and a central
    finite difference."""
    p = ca.DM(TABLE4_ROBOT.vector())
    x, T = ca.MX.sym("x", 8), ca.MX.sym("T")
    x0 = np.array([0.28, 0.1, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    results = []
    for load in (functions.load, functions.load_serialized):
        H, V = load("dm_terms")(x[:4], x[4:], p)
        F = ca.integrator("F", "cvodes",
                          {"x": x, "p": T, "ode": T * ca.vertcat(x[4:], ca.solve(H, -V))},
                          0.0, 1.0, {"abstol": 1e-12, "reltol": 1e-12})
        xf = F(x0=x0, p=T)["xf"]
        results.append((ca.Function("xf", [T], [xf]),
                        ca.Function("J", [T], [ca.jacobian(xf, T)])(0.05).full()))
    (xf, jac_compiled), (_, jac_serialized) = results
    assert np.allclose(jac_compiled, jac_serialized, rtol=1e-9, atol=1e-9)
    h = 1e-6
    fd = (xf(0.05 + h).full() - xf(0.05 - h).full()) / (2 * h)
    assert np.allclose(jac_compiled, fd, rtol=1e-4, atol=1e-4 * np.abs(fd).max())
