# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Post-buckling of a growing organoid, from mesh to Hessian check
#
# This demo builds, step by step, what `organoid postbuckle` does: a mesh of the
# computational domain, the total energy of the paper's model as plain UFL, Newton on its
# first variation, natural continuation in the growth ratio $g$, and a check of the
# stability of the computed state with the eigenvalues of its Hessian.  Run it with
# `python demos/demo_postbuckling.py` (a coarse mesh: about half a minute).
#
# The organoid is a disk of radius 1: a lumen of radius $\alpha_R$ that does not grow and a
# cortex that grows isotropically by $g$, with surface tension $\alpha_\gamma$ on the free
# boundary.  We take the paper's surface-wrinkling case.

# %%
import os

from organoid.fem import compat
from organoid.fem.energy import OrganoidModel
from organoid.fem.imperfection import stroh_imperfection
from organoid.fem.mesh import build_mesh
from organoid.fem.problem import OrganoidProblem
from organoid.numerics.continuation import Natural, continuation
from organoid.params import Params
from organoid.stroh import critical_threshold

params = Params(alpha_R=0.9, alpha_gamma=0.5)
resolution = os.environ.get("ORGANOID_DEMO_RESOLUTION", "coarse")

# %% [markdown]
# ## The linear threshold (Stroh)
# The impedance method gives the critical growth $g_{cr}$ and wavenumber $m_{cr}$.  We
# continue up to just past it.

# %%
th = critical_threshold(params.alpha_R, params.alpha_gamma)
print(f"Stroh: g_cr = {th.g_cr:.6f}, m_cr = {th.m_cr}")
g_max = round(th.g_cr + 0.004, 4)

# %% [markdown]
# ## Mesh and mixed space
# The structured mesh of the rectangle $(R, \Theta) \in (0, 1) \times (0, \pi)$ (Section
# 5.1), and the P2+bubble / P1-discontinuous element, free of spurious modes.

# %%
om = build_mesh(params.alpha_R, resolution)

# %% [markdown]
# ## The problem and its energy
# All the physics is one UFL form (`OrganoidModel.energy`): bulk neo-Hookean energy with
# growth, the incompressibility multiplier, surface tension times the deformed length.  The
# material and growth law are one object (`OrganoidModel(Tissue(material, growth))`); $g$ is
# a `Constant`, so one compiled form serves every step.  The imperfection is a reference
# perturbation of amplitude $10^{-5}$ shaped as the Stroh critical mode.  One
# `OrganoidProblem` owns the mixed space (P2+bubble / P1-discontinuous, free of spurious
# modes), the state, the coefficients and that energy.

# %%
model = OrganoidModel()
imp = stroh_imperfection(om, params, th.m_cr, th.g_cr, amplitude=1e-5)
problem = OrganoidProblem(params, om, "cr", model, imp)
print(f"{om.stats()['cells']} cells, {problem.n_dofs} dofs")

# %% [markdown]
# ## Newton and continuation
# The continuation gets the energy and nothing else: residual and Jacobian are
# `ufl.derivative` of it (SNES Newton, MUMPS, options prefix `organoid_newton_`).  The
# natural method raises $g$ from 1, with smaller steps near $g_{cr}$; the same call with
# `PseudoArclength(...)` passes folds.  Both return a `Branch`.

# %%
observe = problem.observables()
rows = []


def record(point):
    o = observe.evaluate(point.lam)
    rows.append(o)
    print(f"g = {o.g:.5f}   delta_r = {o.delta_r:.3e}   m = {o.m_dominant}")


result = continuation(problem.continuation_problem(), Natural(g_max, lam_near=th.g_cr),
                      monitors=[record])
print(f"continuation {result.status} at g = {result.lam_reached:.5f}")

# %% [markdown]
# ## Is the buckled state stable?
# The Hessian of the same energy at the state held in `w`: its lowest eigenvalues on the
# incompressible subspace (SLEPc) and its inertia (MUMPS $LDL^T$; the negative directions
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
stab.destroy()
assert result.ok and rows[-1].m_dominant == th.m_cr
compat.MPI.COMM_WORLD.barrier()
