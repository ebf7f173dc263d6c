"""
Post-buckling of a growing organoid, from mesh to Hessian check
===============================================================

This demo builds, step by step, what ``organoid postbuckle`` does: a mesh of the
computational domain, the total energy of the paper's model as plain UFL, Newton on its
first variation, natural continuation in the growth ratio :math:`g`, and a check of the
stability of the computed state with the eigenvalues of its Hessian.  Run it with
``python demos/demo_postbuckling.py`` (a coarse mesh: about half a minute).

The organoid is a disk of radius 1: a lumen of radius :math:`\\alpha_R` that does not grow
and a cortex that grows isotropically by :math:`g`, with surface tension
:math:`\\alpha_\\gamma` on the free boundary.  We take the paper's surface-wrinkling case.
"""

# %%
import os

from organoid.fem import compat
from organoid.fem.energy import OrganoidModel
from organoid.fem.imperfection import stroh_imperfection
from organoid.fem.mesh import build_mesh
from organoid.fem.observables import fe_onset
from organoid.fem.problem import OrganoidProblem
from organoid.numerics.continuation import Natural, continuation
from organoid.params import Params
from organoid.stroh import critical_threshold

params = Params(alpha_R=0.9, alpha_gamma=0.5)
resolution = os.environ.get("ORGANOID_DEMO_RESOLUTION", "coarse")

# %%
# The linear threshold (Stroh)
# ----------------------------
# The impedance method gives the critical growth :math:`g_{cr}` and wavenumber :math:`m_{cr}`.  We
# continue up to just past it.

# %%
th = critical_threshold(params.alpha_R, params.alpha_gamma)
print(f"Stroh: g_cr = {th.g_cr:.6f}, m_cr = {th.m_cr}")
g_max = round(th.g_cr + 0.004, 4)

# %%
# Mesh and mixed space
# --------------------
# The structured mesh of the rectangle :math:`(R, \Theta) \in (0, 1) \times (0, \pi)` (Section
# 5.1), and the P2+bubble / P1-discontinuous element, free of spurious modes.

# %%
om = build_mesh(params.alpha_R, resolution)

# %%
# The problem and its energy
# --------------------------
# All the physics is one UFL form (``OrganoidModel.energy``): bulk neo-Hookean energy with
# growth, the incompressibility multiplier, surface tension times the deformed length.  The
# material and growth law are objects (``OrganoidModel(Tissue(material, growth))``); :math:`g` is
# a ``Constant``, so one compiled form serves every step.  The imperfection is a reference
# perturbation of amplitude :math:`10^{-5}` shaped as the Stroh critical mode.  One
# ``OrganoidProblem`` owns the mixed space (P2+bubble / P1-discontinuous, free of spurious
# modes), the state, the coefficients and that energy.

# %%
model = OrganoidModel()
imp = stroh_imperfection(om, params, th.m_cr, th.g_cr, amplitude=1e-5)
problem = OrganoidProblem(params, om, "cr", model, imp)
print(f"{om.stats()['cells']} cells, {problem.n_dofs} dofs")

# %%
# Newton and continuation
# -----------------------
# The continuation gets the energy and nothing else: residual and Jacobian are
# ``ufl.derivative`` of it (SNES Newton, MUMPS, options prefix ``organoid_newton_``).  The
# natural method raises :math:`g` from 1, with smaller steps near :math:`g_{cr}`; the same call with
# ``PseudoArclength(...)`` passes folds.  Both return a ``Branch``.

# %%
observe = problem.observables()
rows = []
below = {}  # the last state below g_cr, for the stability check further down


def record(point):
    o = observe.evaluate(point.lam)
    rows.append(o)
    if o.g < th.g_cr:
        below.update(g=o.g, w=problem.w.x.array.copy())
    print(f"g = {o.g:.5f}   delta_r = {o.delta_r:.3e}   m = {o.m_dominant}")


result = continuation(problem.continuation_problem(), Natural(g_max, lam_near=th.g_cr),
                      monitors=[record])
print(f"continuation {result.status} at g = {result.lam_reached:.5f}")

# %%
# Where does it buckle?
# ---------------------
# With the imperfection the amplitude does not jump at :math:`g_{cr}`: it grows like
# :math:`1/(g_{cr} - g)` as :math:`g` approaches it.  The FE onset (``fe_onset``: the first
# :math:`g` at which :math:`\Delta r` is 100 times its value at the first step) therefore lies
# below :math:`g_{cr}` by about :math:`(1 - g_1/g_{cr})/100`, half a per cent here; together
# with the discretisation error of the coarse mesh it agrees with the Stroh threshold to
# within ``ONSET_TOL``.

ONSET_TOL = 0.01
onset = fe_onset([o.g for o in rows], [o.delta_r for o in rows], factor=100.0)
print(f"FE onset g = {onset:.5f}, {onset / th.g_cr - 1:+.2%} from the Stroh g_cr "
      f"(tolerance {ONSET_TOL:.0%})")

# %%
# Is the buckled state stable?
# ----------------------------
# The Hessian of the same energy at the state held in ``w``: its lowest eigenvalues on the
# incompressible subspace (SLEPc) and its inertia (MUMPS :math:`LDL^T`; the negative directions
# beyond the pressure unknowns are the unstable ones).

# %%
stab = problem.stability()
spec = stab.spectrum(nev=4)
ine = stab.inertia()
for pair in spec.pairs[:4]:
    print(f"lambda = {pair.eigenvalue:+.4e}   m = {pair.m}")
print(f"unstable directions: {ine.unstable} -> the state is "
      f"{'stable' if ine.stable else 'unstable'}")

# %%
# The same check at the last state below the threshold: ``Stability`` reads the state from
# ``problem.w`` and :math:`g` from the coefficients at every call.

problem.w.x.array[:] = below["w"]
problem.w.x.scatter_forward()
problem.set_g(below["g"])
ine_below = stab.inertia()
print(f"g = {below['g']:.5f}: unstable directions: {ine_below.unstable}")

# %%
# The bifurcation diagram
# -----------------------
# The amplitude :math:`\delta_r` of the free surface against :math:`g`: the imperfection
# keeps it small until :math:`g_{cr}` (dashed), where the pattern grows.

# %%
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(5, 3.5))
ax.semilogy([o.g for o in rows], [o.delta_r for o in rows], "o-", ms=3)
ax.axvline(th.g_cr, ls="--", c="grey", label=f"Stroh g_cr = {th.g_cr:.4f}")
ax.set_xlabel("g")
ax.set_ylabel("delta_r")
ax.legend()
fig.tight_layout()

# %%
stab.destroy()
assert result.ok and rows[-1].m_dominant == th.m_cr
assert abs(onset / th.g_cr - 1) < ONSET_TOL
compat.MPI.COMM_WORLD.barrier()
