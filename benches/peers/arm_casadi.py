"""CasADi peer of servo's two-link arm with a passive joint (docs/examples/passive_arm_joint.servo),
projected formulation.

    python arm_casadi.py DIR [GENERATED.rs]

GENERATED.rs is `servo codegen docs/examples/passive_arm_joint.servo` (default:
DIR/passive_arm_joint.rs; run.sh writes it). Writes arm_projected.c (and .h) into DIR with two
functions of the unknowns w, the previous state wn, 1/h and the known signals k, as
crane_casadi.py: `residual` (the implicit-Euler residual F(w, (w - wn)/h, k)) and `jacobian`
(its Jacobian in w, dense, column major); and arm_projected_meta.h with the form's sizes, the
unknowns' indices and the reference order, for newton_ie.c to check its own copies against.

The equations are not transcribed by hand: `translate` reads the generated type's
`eval_invariants` and `eval_residual` and evaluates their statements one by one, each
`let tN: f64 = ...;` temporary, parameter, invariant, w / wdot / k load and `f[i] = ...` store,
with CasADi SX symbols for w, wdot and k and floats for the parameters (their defaults, from
the generated `Default`) and the invariants (`eval_invariants` evaluated in floating point, the
same operations in the same order as the generated Rust). The expressions are servo's own Rust
text: + - * / and `::servo_runtime::math::f(...)` (sin, cos, tan, exp, ln, sqrt, abs, powi,
powf, and the pair sin_cos) read the same in Python. Nothing in it is specific to the arm but
the names.
"""
import math
import os
import re
import sys

import casadi as ca

MODEL = "PassiveArmJoint"
FORM = "Projected"
NAME = "arm_projected"


def _is_num(x):
    return isinstance(x, (int, float))


class _Math:
    """`::servo_runtime::math`'s functions on floats (invariants) or SX (the residual)."""

    @staticmethod
    def _f(fm, fc):
        return lambda x: fm(x) if _is_num(x) else fc(x)

    def __init__(self):
        self.sin = self._f(math.sin, ca.sin)
        self.cos = self._f(math.cos, ca.cos)
        self.tan = self._f(math.tan, ca.tan)
        self.exp = self._f(math.exp, ca.exp)
        self.ln = self._f(math.log, ca.log)
        self.sqrt = self._f(math.sqrt, ca.sqrt)
        self.abs = self._f(abs, ca.fabs)
        self.sin_cos = lambda x: (self.sin(x), self.cos(x))

    @staticmethod
    def powi(x, n):
        return x**n if _is_num(x) else ca.constpow(x, n)

    @staticmethod
    def powf(x, y):
        return x**y if _is_num(x) and _is_num(y) else ca.power(x, y)


class _Obj:
    def __init__(self, **kw):
        self.__dict__.update(kw)


def _block(text, start):
    """The text between the brace that opens at or after `start` and its match."""
    i = text.index("{", start)
    depth = 0
    for j in range(i, len(text)):
        if text[j] == "{":
            depth += 1
        elif text[j] == "}":
            depth -= 1
            if depth == 0:
                return text[i + 1 : j]
    raise ValueError("unbalanced braces")


def _statements(body):
    """`body` split at the semicolons outside brackets and parentheses."""
    out, depth, cur = [], 0, []
    for ch in body:
        if ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        if ch == ";" and depth == 0:
            out.append("".join(cur).strip())
            cur = []
        else:
            cur.append(ch)
    tail = "".join(cur).strip()
    if tail:
        out.append(tail)
    return [" ".join(s.split()) for s in out if s]


def _expr(rust):
    """A generated Rust expression as Python text."""
    e = rust.replace("::servo_runtime::math::", "_m.")
    e = e.replace("f64::NEG_INFINITY", "(-_inf)").replace("f64::INFINITY", "_inf")
    e = e.replace("f64::NAN", "_nan")
    e = re.sub(r"\b(\d+)(?:i32|usize)\b", r"\1", e)
    e = re.sub(r"\b([0-9][0-9.eE+-]*)f64\b", r"\1", e)
    return e


LET = re.compile(r"^let ([A-Za-z_][A-Za-z0-9_]*): f64 = (.*)$")
# `let (ts, tc): (f64, f64) = ::servo_runtime::math::sin_cos(x)`: a sine and a cosine of one
# operand, computed together.
LET_PAIR = re.compile(r"^let \(([A-Za-z_][A-Za-z0-9_]*), ([A-Za-z_][A-Za-z0-9_]*)\): \(f64, f64\) = (.*)$")
STORE = re.compile(r"^(f|out)\[(\d+)(?:usize)?\] = (.*)$")


def _run(body, env, store_name, size):
    """Evaluate the statements of a generated body in `env`; returns the stored vector."""
    out = [None] * size
    for s in _statements(body):
        m = LET.match(s)
        if m:
            env[m.group(1)] = eval(_expr(m.group(2)), env)
            continue
        m = LET_PAIR.match(s)
        if m:
            env[m.group(1)], env[m.group(2)] = eval(_expr(m.group(3)), env)
            continue
        m = STORE.match(s)
        if m and m.group(1) == store_name:
            out[int(m.group(2))] = eval(_expr(m.group(3)), env)
            continue
        if s.startswith("let (w, wdot, k, f)") or s.startswith("let mut out") or s == "out":
            continue
        raise ValueError(f"unexpected statement in the generated body: {s!r}")
    if any(v is None for v in out):
        raise ValueError(f"not every {store_name}[i] is stored")
    return out


def _const(text, ty, name):
    m = re.search(rf"pub const {name}: [^=]*= (.*?);", _impl(text, ty), re.S)
    if not m:
        raise ValueError(f"{ty}::{name} not found")
    return m.group(1)


def _impl(text, ty):
    m = re.search(rf"\nimpl {ty} \{{", text)
    if not m:
        raise ValueError(f"no `impl {ty}` in the generated code")
    return _block(text, m.start() + 1)


def _fn(impl, name):
    m = re.search(rf"pub fn {name}\(", impl)
    if not m:
        raise ValueError(f"no fn {name}")
    # The body's brace: the first `{` after the signature's closing parenthesis.
    depth, i = 0, m.end() - 1
    while True:
        if impl[i] == "(":
            depth += 1
        elif impl[i] == ")":
            depth -= 1
            if depth == 0:
                break
        i += 1
    return _block(impl, i)


def translate(text, model, form):
    """The form `model` + `form` of the generated code `text`: (w, wn, hinv, k, F, meta)."""
    ty = model + form
    # The parameters' defaults.
    default = _block(text, text.index(f"impl ::core::default::Default for {model} {{"))
    params = {
        n: float(eval(_expr(v)))
        for n, v in re.findall(r"\b([A-Za-z_][A-Za-z0-9_]*): ([^,{}]+?),", default)
    }
    p = _Obj(**params)
    impl = _impl(text, ty)
    n = int(_const(text, ty, "N").replace("usize", ""))
    kn = int(_const(text, ty, "KNOWN").replace("usize", ""))
    indices = [int(x) for x in re.findall(r"(\d+)u8", _const(text, ty, "UNKNOWN_INDICES"))]
    orders = [int(x) for x in re.findall(r"(\d+)usize", _const(text, ty, "REFERENCE_ORDERS"))]
    unknowns = re.findall(r'"([^"]*)"', _const(text, ty, "UNKNOWNS"))
    known = re.findall(r'"([^"]*)"', _const(text, ty, "KNOWN_NAMES"))
    base = {"_m": _Math(), "_nan": math.nan, "_inf": math.inf, "__builtins__": {}}
    ninv = re.search(r"pub fn eval_invariants\(params: &\w+\) -> \[f64; (\d+)usize\]", impl)
    invariants = []
    if ninv:
        invariants = _run(_fn(impl, "eval_invariants"), dict(base, params=p), "out",
                          int(ninv.group(1)))
    w = ca.SX.sym("w", n)
    wn = ca.SX.sym("wn", n)
    hinv = ca.SX.sym("hinv")
    k = ca.SX.sym("k", kn)
    wdot = (w - wn) * hinv
    env = dict(base, self=_Obj(params=p, invariants=invariants),
               w=[w[i] for i in range(n)], wdot=[wdot[i] for i in range(n)],
               k=[k[i] for i in range(kn)])
    F = ca.vertcat(*_run(_fn(impl, "eval_residual"), env, "f", n))
    meta = {"n": n, "kn": kn, "indices": indices, "orders": orders, "unknowns": unknowns,
            "known": known, "params": params, "invariants": invariants}
    return w, wn, hinv, k, F, meta


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    out_dir = sys.argv[1]
    src = sys.argv[2] if len(sys.argv) > 2 else os.path.join(out_dir, "passive_arm_joint.rs")
    with open(src) as fh:
        text = fh.read()
    w, wn, hinv, k, F, meta = translate(text, MODEL, FORM)
    residual = ca.Function("residual", [w, wn, hinv, k], [F])
    jacobian = ca.Function("jacobian", [w, wn, hinv, k], [ca.densify(ca.jacobian(F, w))])
    os.chdir(out_dir)
    gen = ca.CodeGenerator(NAME, {"with_header": True})
    gen.add(residual)
    gen.add(jacobian)
    gen.generate()
    with open(f"{NAME}_meta.h", "w") as fh:
        fh.write(f"/* {MODEL}{FORM} as servo generates it (arm_casadi.py). */\n")
        fh.write(f"/* unknowns: {', '.join(meta['unknowns'])}; known: {', '.join(meta['known'])} */\n")
        fh.write(f"#define MODEL_N {meta['n']}\n#define MODEL_KN {meta['kn']}\n")
        fh.write(f"#define MODEL_INDEX {{{', '.join(map(str, meta['indices']))}}}\n")
        fh.write(f"#define MODEL_REFERENCE_ORDERS {{{', '.join(map(str, meta['orders']))}}}\n")
    print(f"wrote {os.getcwd()}/{NAME}.c (casadi {ca.__version__}): {meta['n']} unknowns "
          f"({', '.join(meta['unknowns'])}), indices {meta['indices']}, known "
          f"({', '.join(meta['known'])}), {len(meta['invariants'])} invariants")


if __name__ == "__main__":
    main()
