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

import dolfinx.fem as fem
import ufl

from organoid.fem import compat
from organoid.fem.continuation import continuation
from organoid.fem.energy import OrganoidModel, coefficients
from organoid.fem.imperfection import stroh_imperfection
from organoid.fem.mesh import build_mesh
from organoid.fem.observables import BoundaryProbe, ObservableEvaluator, fe_onset
from organoid.fem.solver import EquilibriumSolver
from organoid.fem.spaces import discretise
from organoid.fem.stability import Stability
from organoid.drivers.radial import mass_form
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
disc = discretise(om, "cr")
print(f"{om.stats()['cells']} cells, {disc.n_dofs} dofs")

# %% [markdown]
# ## The energy
# All the physics is one UFL form: bulk neo-Hookean energy with growth, the
# incompressibility multiplier, surface tension times the deformed length.  The material
# and growth law are objects (`OrganoidModel(material=..., growth=...)`); $g$ is a
# `Constant`, so one compiled form serves every step.  The imperfection is a reference
# perturbation of amplitude $10^{-5}$ shaped as the Stroh critical mode.

# %%
model = OrganoidModel()
coef = coefficients(om.mesh, params, g=1.0)
imp = stroh_imperfection(om, params, th.m_cr, th.g_cr, amplitude=1e-5)
w = fem.Function(disc.W)
u, p = ufl.split(w)
energy = model.energy(u, p, coef, om, dX=imp.dX)

# %% [markdown]
# ## Newton and continuation
# The solver gets the energy and nothing else: residual and Jacobian are
# `ufl.derivative` of it (SNES, MUMPS, options prefix `organoid_newton_`).  The
# continuation raises $g$ from 1, with smaller steps near $g_{cr}$.

# %%
solver = EquilibriumSolver(energy.total, w, disc.bcs)
observe = ObservableEvaluator(om, w, energy, params, imp.dX, model=model)
rows = []
below = {}  # the last state below g_cr, for the stability check further down


def record(step):
    o = observe.evaluate(step.g)
    rows.append(o)
    if o.g < th.g_cr:
        below.update(g=o.g, w=w.x.array.copy())
    print(f"g = {o.g:.5f}   delta_r = {o.delta_r:.3e}   m = {o.m_dominant}")


result = continuation(solver, lambda g: coef.set(g=g), g_max, g_cr=th.g_cr, callback=record)
print(f"continuation {result.status} at g = {result.g_reached:.5f}")

# %% [markdown]
# ## Where does it buckle?
# With the imperfection the amplitude does not jump at $g_{cr}$: it grows like
# $1/(g_{cr} - g)$ as $g$ approaches it.  The FE onset (`fe_onset`: the first $g$ at which
# $\Delta r$ is 100 times its value at the first step) therefore lies below $g_{cr}$ by
# about $(1 - g_1/g_{cr})/100$, half a per cent here; together with the discretisation
# error of the coarse mesh it agrees with the Stroh threshold to within `ONSET_TOL`.

# %%
ONSET_TOL = 0.01
onset = fe_onset([o.g for o in rows], [o.delta_r for o in rows], factor=100.0)
print(f"FE onset g = {onset:.5f}, {onset / th.g_cr - 1:+.2%} from the Stroh g_cr "
      f"(tolerance {ONSET_TOL:.0%})")

# %% [markdown]
# ## Is the buckled state stable?
# The Hessian of the same energy at the state held in `w`: its lowest eigenvalues on the
# incompressible subspace (SLEPc) and its inertia (MUMPS $LDL^T$; the negative directions
# beyond the pressure unknowns are the unstable ones).

# %%
probe = BoundaryProbe(om, disc.W)
stab = Stability(energy.total, w, disc.bcs, mass_form(disc.W, om),
                 n_constrained=disc.n_pressure_dofs, classify=probe.classify)
spec = stab.spectrum(nev=4)
ine = stab.inertia()
for pair in spec.pairs[:4]:
    print(f"lambda = {pair.eigenvalue:+.4e}   m = {pair.m}")
print(f"unstable directions: {ine.unstable} -> the state is "
      f"{'stable' if ine.stable else 'unstable'}")

# %% [markdown]
# The same check at the last state below the threshold: `Stability` reads the state from
# `w` and $g$ from the coefficients at every call.

# %%
w.x.array[:] = below["w"]
coef.set(g=below["g"])
ine_below = stab.inertia()
print(f"g = {below['g']:.5f}: unstable directions: {ine_below.unstable}")

# %%
stab.destroy()
solver.destroy()
assert result.ok and rows[-1].m_dominant == th.m_cr
assert abs(onset / th.g_cr - 1) < ONSET_TOL
compat.MPI.COMM_WORLD.barrier()
