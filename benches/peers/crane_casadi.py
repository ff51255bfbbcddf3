"""CasADi peer of servo's crane (models/crane.servo), original or substituted formulation.

    python crane_casadi.py DIR [original|substituted]

Writes crane_FORM.c (and .h) into DIR with two functions of the unknowns w, the previous
state wn, 1/h and the known signals k: `residual` (the implicit-Euler residual
F(w, (w - wn)/h, k)) and `jacobian` (its Jacobian in w, dense, column major). The equations
are servo's own (`servo codegen models/crane.servo`, each form's eval_residual), with the
unknowns and known signals in the same order.
"""
import os
import sys

import casadi as ca

mc, J, mL, g = 10.0, 1.0, 2.0, 9.81


def original():
    """servo's original form: w = [xc, l, xL, yL, der(xc), der(l), der(xL), der(yL),
    lambda1, F1, F2], k = (zx_d, zy_d)."""
    w = ca.SX.sym("w", 11)
    wn = ca.SX.sym("wn", 11)
    hinv = ca.SX.sym("hinv")
    k = ca.SX.sym("k", 2)
    xc, l, xL, yL, vxc, vl, vxL, vyL, lam, F1, F2 = ca.vertsplit(w)
    wdot = (w - wn) * hinv
    dxc, dl, dxL, dyL, dvxc, dvl, dvxL, dvyL = ca.vertsplit(wdot[:8])
    F = ca.vertcat(
        dxc - vxc,
        dl - vl,
        dxL - vxL,
        dyL - vyL,
        mc * dvxc + lam * (2 * xL - 2 * xc) - F1,
        J * dvl + 2 * l * lam - F2,
        mL * dvxL + lam * (-2 * xL + 2 * xc),
        g * mL + mL * dvyL - 2 * lam * yL,
        yL**2 + (xL - xc) ** 2 - l**2,
        xL - k[0],
        yL - k[1],
    )
    return w, wn, hinv, k, F


def substituted():
    """servo's substituted form: w = [xc, l, der(xc), der(l), lambda1, F1, F2],
    k = (zx_d, zx_d', zx_d'', zy_d, zy_d', zy_d'')."""
    w = ca.SX.sym("w", 7)
    wn = ca.SX.sym("wn", 7)
    hinv = ca.SX.sym("hinv")
    k = ca.SX.sym("k", 6)
    xc, l, vxc, vl, lam, F1, F2 = ca.vertsplit(w)
    wdot = (w - wn) * hinv
    dxc, dl, dvxc, dvl = ca.vertsplit(wdot[:4])
    zx, zxdd, zy, zydd = k[0], k[2], k[3], k[5]
    F = ca.vertcat(
        dxc - vxc,
        dl - vl,
        mc * dvxc + lam * (2 * zx - 2 * xc) - F1,
        J * dvl + 2 * l * lam - F2,
        lam * (2 * xc - 2 * zx) + mL * zxdd,
        g * mL - 2 * lam * zy + mL * zydd,
        zy**2 + (xc - zx) ** 2 - l**2,
    )
    return w, wn, hinv, k, F


form = sys.argv[2] if len(sys.argv) > 2 else "original"
w, wn, hinv, k, F = {"original": original, "substituted": substituted}[form]()
residual = ca.Function("residual", [w, wn, hinv, k], [F])
jacobian = ca.Function("jacobian", [w, wn, hinv, k], [ca.densify(ca.jacobian(F, w))])
# CasADi writes crane_casadi.c and .h into the current directory: the one given, if any.
if len(sys.argv) > 1:
    os.chdir(sys.argv[1])
gen = ca.CodeGenerator(f"crane_{form}", {"with_header": True})
gen.add(residual)
gen.add(jacobian)
gen.generate()
print(f"wrote {os.getcwd()}/crane_{form}.c (casadi {ca.__version__})")
