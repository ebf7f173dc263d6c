"""Generic numerics that know no organoid: Newton, natural and pseudo-arclength
continuation, Koiter analysis, the Hessian's spectrum and inertia, UFL form helpers, PETSc
option plumbing and state transfer between nested meshes.  Every solver here takes a UFL
energy (or residual) and a state; none imports the organoid's physics, meshes or drivers,
and each is tested on toy problems with known answers."""
