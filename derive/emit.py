"""SymPy → CasADi SX → generated/: serialized Functions, C source, manifest.json, DERIVATION.md.

`build(sections)` converts every FunctionSpec into a CasADi Function with named inputs and
outputs and checks it numerically against its SymPy expressions; `write(sections, target)`
writes everything into a temporary folder beside `target` and swaps it in only when all of
it succeeded, so a failed derivation leaves the old generated/ intact.

The C source holds, for every function `f`, also `jac_f`, `fwd1_f` and `adj1_f` — the names
under which `casadi.external` looks up the Jacobian and the forward/reverse derivatives,
so integrators (IDAS, CVODES) calling the compiled functions get exact derivatives; for
specs with derivative_order 2 (the model functions used inside integrators) also the
derivatives of those, which forward sensitivities (e.g. d x(T)/d T) need.
"""
from __future__ import annotations

import hashlib
import importlib
import json
import operator
import os
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp

from derive.document import derivation_markdown
from derive.section import FunctionSpec, Section

DERIVE_DIR = Path(__file__).resolve().parent
REPO = DERIVE_DIR.parent
GENERATED = REPO / "generated"
C_SOURCE = "monopod_functions.c"
MANIFEST = "manifest.json"
DERIVATION = "DERIVATION.md"
# 2: param_names is the plain list of the one parameter vector, param_input its name
FORMAT_VERSION = 2


# --------------------------------------------------------------------------- SymPy → CasADi

_UNARY = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.asin: ca.asin, sp.acos: ca.acos,
    sp.atan: ca.atan, sp.exp: ca.exp, sp.log: ca.log, sp.sinh: ca.sinh, sp.cosh: ca.cosh,
    sp.tanh: ca.tanh, sp.Abs: ca.fabs, sp.sign: ca.sign, sp.floor: ca.floor, sp.ceiling: ca.ceil,
}
_RELATIONS = {
    sp.StrictGreaterThan: lambda a, b: a > b, sp.GreaterThan: lambda a, b: a >= b,
    sp.StrictLessThan: lambda a, b: a < b, sp.LessThan: lambda a, b: a <= b,
    sp.Equality: lambda a, b: a == b, sp.Unequality: lambda a, b: a != b,
}


class _Converter:
    """Converts SymPy expressions to CasADi SX, sharing identical subexpressions."""

    def __init__(self, symbols: dict[sp.Symbol, ca.SX]):
        self.memo: dict[sp.Basic, ca.SX] = dict(symbols)

    def __call__(self, expr: sp.Basic) -> ca.SX:
        expr = sp.sympify(expr)
        if expr in self.memo:
            return self.memo[expr]
        result = self._convert(expr)
        self.memo[expr] = result
        return result

    def _convert(self, e: sp.Basic) -> ca.SX:
        if isinstance(e, sp.Symbol):
            raise ValueError(f"symbol {e} is not among the function's inputs")
        if e is sp.true:
            return ca.SX(1)
        if e is sp.false:
            return ca.SX(0)
        if e.is_Number or isinstance(e, sp.NumberSymbol):
            value = float(e)
            return ca.SX(value)
        if isinstance(e, sp.Add):
            return _fold(operator.add, [self(a) for a in e.args])
        if isinstance(e, sp.Mul):
            return _fold(operator.mul, [self(a) for a in e.args])
        if isinstance(e, sp.Pow):
            base, expo = e.args
            b = self(base)
            if expo.is_Number:
                if expo == -1:
                    return 1 / b
                if expo == sp.Rational(1, 2):
                    return ca.sqrt(b)
                if expo == sp.Rational(-1, 2):
                    return 1 / ca.sqrt(b)
                if expo == 2:
                    return ca.constpow(b, 2)
                return ca.constpow(b, float(expo))
            return ca.power(b, self(expo))
        if isinstance(e, sp.atan2):
            return ca.atan2(self(e.args[0]), self(e.args[1]))
        if isinstance(e, (sp.Max, sp.Min)):
            op = ca.fmax if isinstance(e, sp.Max) else ca.fmin
            return _fold(op, [self(a) for a in e.args])
        if isinstance(e, sp.Piecewise):
            out = None
            for value, cond in reversed(e.args):
                v = self(value)
                if cond is sp.true:
                    out = v
                else:
                    if out is None:
                        raise ValueError(f"Piecewise without a default branch: {e}")
                    out = ca.if_else(self(cond), v, out)
            return out
        if type(e) in _RELATIONS:
            return _RELATIONS[type(e)](self(e.args[0]), self(e.args[1]))
        if isinstance(e, sp.And):
            return _fold(ca.logic_and, [self(a) for a in e.args])
        if isinstance(e, sp.Or):
            return _fold(ca.logic_or, [self(a) for a in e.args])
        if isinstance(e, sp.Not):
            return ca.logic_not(self(e.args[0]))
        if isinstance(e, sp.Function) and e.func in _UNARY:
            return _UNARY[e.func](self(e.args[0]))
        raise NotImplementedError(f"no CasADi counterpart for {type(e).__name__}: {e}")


def _fold(op, args):
    out = args[0]
    for a in args[1:]:
        out = op(out, a)
    return out


def _shape(value: sp.Basic) -> tuple[int, int]:
    return tuple(value.shape) if isinstance(value, sp.MatrixBase) else (1, 1)


def _entries(value: sp.Basic) -> list[sp.Basic]:
    """Entries in CasADi's column-major order."""
    if isinstance(value, sp.MatrixBase):
        rows, cols = value.shape
        return [value[i, j] for j in range(cols) for i in range(rows)]
    return [value]


def to_casadi(spec: FunctionSpec) -> ca.Function:
    """The CasADi SX Function of a FunctionSpec, with named inputs and outputs, dense outputs
    (a composed spec's own Function, its names checked)."""
    if spec.compose is not None:
        fn = spec.compose()
        names = ([fn.name_in(i) for i in range(fn.n_in())],
                 [fn.name_out(i) for i in range(fn.n_out())])
        if fn.name() != spec.name or names != ([n for n, _ in spec.inputs],
                                                [n for n, _ in spec.outputs]):
            raise ValueError(f"{spec.name}: the composed Function {fn} does not match the spec")
        return fn
    symbols: dict[sp.Symbol, ca.SX] = {}
    sx_inputs = []
    for name, value in spec.inputs:
        rows, cols = _shape(value)
        sym = ca.SX.sym(name, rows, cols)
        for k, entry in enumerate(_entries(value)):
            if not isinstance(entry, sp.Symbol):
                raise ValueError(f"{spec.name}: input {name} entry {entry} is not a symbol")
            if entry in symbols:
                raise ValueError(f"{spec.name}: symbol {entry} appears in two inputs")
            symbols[entry] = sym[k]
        sx_inputs.append(sym)
    convert = _Converter(symbols)
    sx_outputs = []
    for name, value in spec.outputs:
        rows, cols = _shape(value)
        out = ca.SX(rows, cols)
        for k, entry in enumerate(_entries(value)):
            try:
                out[k % rows, k // rows] = convert(entry)
            except ValueError as err:
                raise ValueError(f"{spec.name}: output {name}: {err}") from None
        sx_outputs.append(ca.densify(out))
    return ca.Function(spec.name, sx_inputs, sx_outputs,
                       [n for n, _ in spec.inputs], [n for n, _ in spec.outputs])


# --------------------------------------------------------------------------- numerical self-check

def _sample(symbol: sp.Symbol, rng: np.random.Generator) -> float:
    """A point respecting the symbol's assumptions (positive → (0.5, 2), else (−1, 1))."""
    if symbol.is_positive:
        return float(rng.uniform(0.5, 2.0))
    if symbol.is_nonnegative:
        return float(rng.uniform(0.0, 1.0))
    return float(rng.uniform(-1.0, 1.0))


def sample_inputs(spec: FunctionSpec, rng: np.random.Generator) -> tuple[dict, list[np.ndarray]]:
    """Random values for every input symbol: (symbol → value, CasADi input arrays)."""
    values, arrays = {}, []
    for _, value in spec.inputs:
        rows, cols = _shape(value)
        entries = _entries(value)
        for s in entries:
            values[s] = _sample(s, rng)
        arrays.append(np.array([values[s] for s in entries]).reshape((cols, rows)).T)
    return values, arrays


def _output_evaluators(spec: FunctionSpec, symbols: list[sp.Symbol]) -> list:
    """Per output, a numpy function of `symbols` (lambdified once: printing the large
    expressions is the costly step, evaluating them is not) and the output's shape."""
    matrices = [value if isinstance(value, sp.MatrixBase) else sp.Matrix([[value]])
                for _, value in spec.outputs]
    return [(sp.lambdify(symbols, matrix, modules="numpy"), matrix.shape) for matrix in matrices]


def sympy_reference(spec: FunctionSpec, points: int = 5,
                    seed: int = 0) -> list[tuple[list[np.ndarray], list[np.ndarray]]]:
    """The SymPy outputs at `points` seeded random inputs (sample_inputs): per point the
    CasADi input arrays and the outputs evaluated with numpy (NaN where undefined)."""
    rng = np.random.default_rng(seed)
    samples = [sample_inputs(spec, rng) for _ in range(points)]
    symbols = [s for _, value in spec.inputs for s in _entries(value)]  # sample_inputs' order
    evaluators = _output_evaluators(spec, symbols)
    reference = []
    for values, arrays in samples:
        outs = []
        for fn, shape in evaluators:
            with np.errstate(all="ignore"):
                out = np.array(fn(*[values[s] for s in symbols]), dtype=complex).reshape(shape)
            undefined = np.abs(out.imag) > 1e-12 * (1.0 + np.abs(out.real))
            outs.append(np.where(undefined, np.nan, out.real))
        reference.append((arrays, outs))
    return reference


def check_numerically(spec: FunctionSpec, fn: ca.Function, points: int = 5, seed: int = 0,
                      rtol: float = 1e-10, reference: list | None = None) -> None:
    """Raise ArithmeticError unless the CasADi Function equals the SymPy outputs at seeded
    points (a composed spec: unless its reference check passes). `reference`: the
    sympy_reference(spec, points, seed) if already computed."""
    if spec.compose is not None:
        spec.reference(fn)
        return
    if reference is None:
        reference = sympy_reference(spec, points, seed)
    for arrays, expected in reference:
        with np.errstate(all="ignore"):
            got = [np.array(o.full()) for o in fn.call(arrays)]
        for (name, _), e, g in zip(spec.outputs, expected, got, strict=True):
            defined = np.isfinite(e)  # where SymPy's value is undefined no value is right
            if not np.allclose(e[defined], g[defined], rtol=rtol, atol=rtol):
                raise ArithmeticError(f"{spec.name}.{name}: CasADi {g.tolist()} != "
                                      f"SymPy {e.tolist()}")


# --------------------------------------------------------------------------- files

ALWAYS_HASHED = ("__init__.py", "__main__.py", "document.py", "emit.py", "verify.py",
                 "section.py")


def source_files() -> list[str]:
    """derive/ files (relative paths, sorted) that produced the derivation: the pipeline
    itself plus every derive module imported so far (call after derive_sections())."""
    files = set(ALWAYS_HASHED)
    for module in list(sys.modules.values()):
        path = getattr(module, "__file__", None)
        if path and Path(path).resolve().parent == DERIVE_DIR:
            files.add(Path(path).name)
    return sorted(files)


def provenance(files: list[str]) -> dict:
    """What generated/ was made from: sources_sha256 over the given derive/ sources (relative
    path and bytes, in the given order), the SymPy and CasADi versions, and `sources`, each
    file's own sha256 ("missing" if absent). Every file is read once."""
    combined, per_file = hashlib.sha256(), {}
    for name in files:
        path = DERIVE_DIR / name
        data = path.read_bytes() if path.exists() else None
        per_file[name] = hashlib.sha256(data).hexdigest() if data is not None else "missing"
        combined.update(name.encode() + b"\0")
        combined.update(data if data is not None else b"missing")
        combined.update(b"\0")
    return {"sources_sha256": combined.hexdigest(), "sympy": sp.__version__,
            "casadi": ca.__version__, "sources": per_file}


SECTION_MODULES = ("detailed_model", "simple_model", "terrain", "xmp2", "mp")


def derive_sections() -> list[Section]:
    """Run every derivation module's derive(), in a fixed order, with a bar of the sections
    on a terminal's stderr (about 15 s in all)."""
    from tqdm import tqdm

    sections = []
    bar = tqdm(SECTION_MODULES, unit="section", delay=1.0, file=sys.stderr,
               disable=not sys.stderr.isatty())
    for name in bar:
        bar.set_description(f"derive {name}", refresh=False)
        sections.append(importlib.import_module(f"derive.{name}").derive())
    return sections


@dataclass
class Built:
    """A section's functions converted to CasADi; `references`: the sympy_reference of each
    function checked against its SymPy expressions, by name (reused to check the saved file)."""

    section: Section
    functions: list[tuple[FunctionSpec, ca.Function]]
    references: dict[str, list] = field(default_factory=dict)


def build(sections: list[Section], check: bool = True) -> list[Built]:
    """Convert every FunctionSpec (unique names enforced) and check it numerically."""
    seen: set[str] = set()
    built = []
    for section in sections:
        b = Built(section, [])
        for spec in section.functions:
            if spec.name in seen:
                raise ValueError(f"function {spec.name} is defined twice")
            seen.add(spec.name)
            fn = to_casadi(spec)
            if check:
                if spec.compose is None:
                    b.references[spec.name] = sympy_reference(spec)
                check_numerically(spec, fn, reference=b.references.get(spec.name))
            b.functions.append((spec, fn))
        built.append(b)
    return built


def _io(fn: ca.Function, i: int, kind: str) -> dict:
    sp_ = fn.sparsity_in(i) if kind == "in" else fn.sparsity_out(i)
    name = fn.name_in(i) if kind == "in" else fn.name_out(i)
    return {"name": name, "shape": [sp_.size1(), sp_.size2()]}


def manifest_dict(built: list[Built]) -> dict:
    functions = {}
    for b in built:
        for spec, fn in b.functions:
            functions[spec.name] = {
                "name": spec.name,
                "doc": spec.doc,
                "section": b.section.title,
                "inputs": [_io(fn, i, "in") for i in range(fn.n_in())],
                "outputs": [_io(fn, i, "out") for i in range(fn.n_out())],
                **_param_vector(spec),
                "files": {"casadi": f"{spec.name}.casadi", "c": C_SOURCE},
                "c_symbols": [f.name() for f in _derivatives(fn, spec.derivative_order)],
            }
    files = source_files()
    return {"format": FORMAT_VERSION, **provenance(files), "c_source": C_SOURCE,
            "functions": functions}


def _param_vector(spec: FunctionSpec) -> dict:
    """Manifest keys of a function's parameter-vector input: `param_input`, its
    name, and `param_names`, the element names in order; none when it takes no such vector.
    A function takes at most one."""
    if not spec.param_names:
        return {}
    if len(spec.param_names) > 1:
        raise ValueError(f"{spec.name} has parameter vectors {sorted(spec.param_names)}; "
                         "the manifest format allows one")
    (name, elements), = spec.param_names.items()
    return {"param_input": name, "param_names": list(elements)}


def _derivatives(fn: ca.Function, order: int) -> list[ca.Function]:
    """fn with the derivatives casadi.external looks up by name (none for order 0): jac_,
    fwd1_, adj1_; for
    order 2 also the second-order ones that forward sensitivities through an integrator
    need (the integrator differentiates the forward-mode function again: fwd1_fwd1_, …)."""
    if order not in (0, 1, 2):
        raise ValueError(f"derivative_order = {order} of {fn.name()} must be 0, 1 or 2")
    if order == 0:
        return [fn]
    first = [fn.jacobian(), fn.forward(1), fn.reverse(1)]
    second = [d for f in first[1:] for d in (f.jacobian(), f.forward(1))] + [first[0].jacobian()]
    return [fn, *first, *(second if order == 2 else [])]


def c_source(built: list[Built], folder: Path) -> Path:
    """Write the C source of every function and its derivatives into `folder`."""
    cg = ca.CodeGenerator(C_SOURCE, {"with_header": False, "casadi_int": "long long int"})
    for b in built:
        for spec, fn in b.functions:
            for derivative in _derivatives(fn, spec.derivative_order):
                cg.add(derivative)
    cwd = os.getcwd()
    try:
        os.chdir(folder)
        cg.generate()
    finally:
        os.chdir(cwd)
    return folder / C_SOURCE


def write(sections: list[Section], target: Path = GENERATED) -> dict:
    """Write generated/ for `sections` via a temporary folder; return the manifest."""
    built = build(sections)
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".generated-", dir=target.parent))
    tmp.chmod(0o755)
    try:
        for b in built:
            for spec, fn in b.functions:
                fn.save(str(tmp / f"{spec.name}.casadi"))
                again = ca.Function.load(str(tmp / f"{spec.name}.casadi"))
                check_numerically(spec, again, reference=b.references.get(spec.name))
        c_source(built, tmp)
        manifest = manifest_dict(built)
        (tmp / DERIVATION).write_text(derivation_markdown(sections))
        file_sha256 = {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
                       for p in sorted(tmp.iterdir())}  # every file but the manifest
        manifest["c_source_sha256"] = file_sha256[C_SOURCE]
        manifest["file_sha256"] = file_sha256
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=2, ensure_ascii=False) + "\n")
        _swap(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return manifest


def _swap(new: Path, target: Path) -> None:
    """Replace `target` by `new` with two renames (the old folder is removed afterwards)."""
    old = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=".generated-old-", dir=target.parent))
        old.rmdir()
        target.rename(old)
    new.rename(target)
    if old is not None:
        shutil.rmtree(old)
