// Physical half disk {|x| < 1, y > 0} (lengths in units of R_o) with the lumen circle
// |x| = alpha_R as an internal curve: the image of the computational domain under
// g(X) = (X1 cos X2, X1 sin X2) (organoid kind "halfdisk").  Unstructured triangles,
// finest on the interface and the free boundary:
//   size = h_centre at the origin, linear in |x| down to h_interface on |x| = alpha_R,
//   then linear to h_free on |x| = 1,
// with h_free = pi/n_theta and h_interface = alpha_R pi/n_theta, the spacings of the
// structured polar mesh with n_theta cells along Theta, but at most half the cortex
// thickness.  The origin is a mesh vertex (it lies on the straight edge): the centre
// condition u = 0 must be imposed there pointwise, there is no CENTRE facet.
// Usage:  gmsh -2 -setnumber alpha_R 0.9 meshes/halfdisk.geo   (n_theta = 40 / 96 / 192
// for organoid's coarse / default / fine).

DefineConstant[
  alpha_R = {0.9, Min 0.01, Max 0.99, Name "Parameters/alpha_R"},
  n_theta = {96,  Name "Parameters/n_theta"}
];
Include "options.geo";

h_arc = Pi / n_theta;
h_free = Min(h_arc, (1 - alpha_R) / 2);
h_interface = Min(alpha_R * h_arc, (1 - alpha_R) / 2);
h_centre = 4 * h_arc;              // the lumen core carries smooth fields: coarser

Point(1) = {0,        0,       0};
Point(2) = {alpha_R,  0,       0};
Point(3) = {1,        0,       0};
Point(4) = {0,        alpha_R, 0};
Point(5) = {0,        1,       0};
Point(6) = {-alpha_R, 0,       0};
Point(7) = {-1,       0,       0};

Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {7, 6};
Line(4) = {6, 1};
Circle(5) = {2, 1, 4};             // interface
Circle(6) = {4, 1, 6};
Circle(7) = {3, 1, 5};             // free boundary
Circle(8) = {5, 1, 7};

Curve Loop(1) = {1, 5, 6, 4};
Plane Surface(1) = {1};            // lumen
Curve Loop(2) = {2, 7, 8, 3, -6, -5};
Plane Surface(2) = {2};            // cortex

Field[1] = MathEval;
Field[1].F = Sprintf(StrCat("%.17g + (%.17g) * min(sqrt(x*x + y*y) / %.17g, 1)",
                            " + (%.17g) * max(sqrt(x*x + y*y) - %.17g, 0)"),
                     h_centre, h_interface - h_centre, alpha_R,
                     (h_free - h_interface) / (1 - alpha_R), alpha_R);
Background Field = 1;

// organoid.fem.mesh tags: SYM_BOTTOM=2, INTERFACE=4, FREE=5; LUMEN=1, CORTEX=2.
Physical Curve("sym_bottom", 2) = {1, 2, 3, 4};
Physical Curve("interface", 4) = {5, 6};
Physical Curve("free", 5) = {7, 8};
Physical Surface("lumen", 1) = {1};
Physical Surface("cortex", 2) = {2};
