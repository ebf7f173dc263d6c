// Computational domain Omega_n = (0, 1) x (0, pi) of Section 5.1, coordinates
// X1 = R / R_o, X2 = Theta: the mesh of the paper's Fig. mesh (organoid kind "gmsh").
//   lumen  0 < X1 < alpha_R : unstructured triangles, size decreasing linearly in X1 from
//                             h_centre at X1 = 0 to the cortex spacing pi/n_theta at alpha_R
//   cortex alpha_R < X1 < 1 : structured (transfinite) triangles, n_theta cells along X2,
//                             layers of thickness ~h_radial across the cortex
// Usage:  gmsh -2 -setnumber alpha_R 0.9 meshes/computational.geo
// The defaults are organoid's "default" resolution; "coarse" is
//   -setnumber h_centre 0.4 -setnumber n_theta 48 -setnumber h_radial 0.025
// and "fine" halves every size (0.12, 3100, 0.0025).  organoid.fem.mesh sets the same
// numbers through ONELAB ("Parameters/<name>"), so both routes give the same mesh.

DefineConstant[
  alpha_R  = {0.9,   Min 0.01, Max 0.99, Name "Parameters/alpha_R"},
  h_centre = {0.24,  Name "Parameters/h_centre"},   // triangle size at X1 = 0
  n_theta  = {1550,  Name "Parameters/n_theta"},    // cells along X2 on X1 = alpha_R and 1
  h_radial = {0.005, Name "Parameters/h_radial"}    // target thickness of a cortex layer
];
Include "options.geo";

h_interface = Pi / n_theta;
n_cortex = Max(1, Round((1 - alpha_R) / h_radial));

Point(1) = {0,       0,  0};
Point(2) = {alpha_R, 0,  0};
Point(3) = {1,       0,  0};
Point(4) = {1,       Pi, 0};
Point(5) = {alpha_R, Pi, 0};
Point(6) = {0,       Pi, 0};

Line(1) = {1, 2};  // X2 = 0, lumen
Line(2) = {2, 3};  // X2 = 0, cortex
Line(3) = {3, 4};  // X1 = 1, free boundary
Line(4) = {4, 5};  // X2 = pi, cortex
Line(5) = {5, 6};  // X2 = pi, lumen
Line(6) = {6, 1};  // X1 = 0, centre
Line(7) = {2, 5};  // X1 = alpha_R, interface

Curve Loop(1) = {1, 7, 5, 6};
Plane Surface(1) = {1};            // lumen
Curve Loop(2) = {2, 3, 4, -7};
Plane Surface(2) = {2};            // cortex

Transfinite Curve{3, 7} = n_theta + 1;
Transfinite Curve{2, 4} = n_cortex + 1;
Transfinite Surface{2} = {2, 3, 4, 5} Alternate;

// Lumen size, linear in X1; the transfinite cortex ignores it.
Field[1] = MathEval;
Field[1].F = Sprintf("%.17g + (%.17g) * x", h_centre, (h_interface - h_centre) / alpha_R);
Background Field = 1;

// organoid.fem.mesh tags: CENTRE=1, SYM_BOTTOM=2, SYM_TOP=3, INTERFACE=4, FREE=5;
// LUMEN=1, CORTEX=2.
Physical Curve("centre", 1) = {6};
Physical Curve("sym_bottom", 2) = {1, 2};
Physical Curve("sym_top", 3) = {4, 5};
Physical Curve("interface", 4) = {7};
Physical Curve("free", 5) = {3};
Physical Surface("lumen", 1) = {1};
Physical Surface("cortex", 2) = {2};
