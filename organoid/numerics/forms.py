"""UFL form helpers of the generic continuation / bifurcation layer (no organoid physics).

Convention (used by organoid.numerics.arclength and organoid.numerics.koiter): the load parameter is
a dolfinx.fem.Constant ``lam`` wrapped *once* as ``lam_var = ufl.variable(lam)``; the
energy Pi(w; lam) is written in terms of ``lam_var``.  Derivatives with respect to the
state are ``ufl.derivative``; the derivative with respect to the load is
:func:`parameter_derivative` (``ufl.derivative`` with respect to a Constant does not work
in UFL 2022.2, ``ufl.diff`` of every integrand with respect to the variable does).
"""
from __future__ import annotations

import ufl
from ufl.algorithms import expand_derivatives
from ufl.constantvalue import Zero


def parameter_derivative(form: ufl.Form, var) -> ufl.Form:
    """d form / d var for a ufl.variable `var` appearing in the integrands: every integral is
    rebuilt with its integrand differentiated (measure, domain and metadata are kept).
    An integral whose derivative vanishes identically is dropped; if all vanish, the result
    is an empty Form (assemble it with care: dolfinx cannot compile an empty form, see
    :func:`is_zero`)."""
    integrals = []
    for itg in form.integrals():
        d = expand_derivatives(ufl.diff(itg.integrand(), var))
        if isinstance(d, Zero):
            continue
        integrals.append(itg.reconstruct(integrand=d))
    return ufl.Form(integrals)


def is_zero(form: ufl.Form) -> bool:
    """True for a form without integrals (e.g. a vanishing parameter derivative)."""
    return len(form.integrals()) == 0


def variations(energy: ufl.Form, w, test=None, trial=None):
    """(R, J): residual dPi/dw[v] and Jacobian d2Pi/dw2[du, v] of an energy."""
    V = w.function_space
    v = test if test is not None else ufl.TestFunction(V)
    du = trial if trial is not None else ufl.TrialFunction(V)
    R = ufl.derivative(energy, w, v)
    return R, ufl.derivative(R, w, du)


def directional(form: ufl.Form, w, *directions) -> ufl.Form:
    """Repeated Gateaux derivative of `form` at w in the given directions (Functions or
    arguments): directional(Pi, w, phi, phi, phi) = Pi'''(w)[phi, phi, phi]."""
    out = form
    for d in directions:
        out = ufl.derivative(out, w, d)
    return out


__all__ = ["parameter_derivative", "is_zero", "variations", "directional"]
