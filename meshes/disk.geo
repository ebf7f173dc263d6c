// Full physical disk |x| < 1 (lengths in units of R_o) with the lumen circle |x| = alpha_R
// as an internal curve (organoid kind "disk").  Sizes as in halfdisk.geo: h_centre at the
// origin, linear in |x| to h_interface on the interface and to h_free on |x| = 1.
// The diameter y = 0 is an internal (untagged) curve: it makes the origin, (+-alpha_R, 0)
// and (+-1, 0) mesh vertices, for pointwise constraints on the rigid motions (there is no
// CENTRE facet).  An origin embedded with `Point In Surface` instead is cocircular with
// every interface node and gmsh 4.8 leaves a fan of slivers around it when the cortex is
// thin (alpha_R ~ 0.99).
// Usage:  gmsh -2 -setnumber alpha_R 0.9 meshes/disk.geo   (n_theta = 40 / 96 / 192 for
// organoid's coarse / default / fine; n_theta counts cells on a half circle).

DefineConstant[
  alpha_R = {0.9, Min 0.01, Max 0.99, Name "Parameters/alpha_R"},
  n_theta = {96,  Name "Parameters/n_theta"}
];
Include "options.geo";

h_arc = Pi / n_theta;
h_free = Min(h_arc, (1 - alpha_R) / 2);
h_interface = Min(alpha_R * h_arc, (1 - alpha_R) / 2);
h_centre = 4 * h_arc;

Point(1) = {0,        0,        0};
Point(2) = {alpha_R,  0,        0};
Point(3) = {1,        0,        0};
Point(4) = {0,        alpha_R,  0};
Point(5) = {0,        1,        0};
Point(6) = {-alpha_R, 0,        0};
Point(7) = {-1,       0,        0};
Point(8) = {0,        -alpha_R, 0};
Point(9) = {0,        -1,       0};

Line(1) = {1, 2};                  // the diameter y = 0
Line(2) = {2, 3};
Line(3) = {7, 6};
Line(4) = {6, 1};
Circle(5) = {2, 1, 4};             // interface
Circle(6) = {4, 1, 6};
Circle(7) = {6, 1, 8};
Circle(8) = {8, 1, 2};
Circle(9) = {3, 1, 5};             // free boundary
Circle(10) = {5, 1, 7};
Circle(11) = {7, 1, 9};
Circle(12) = {9, 1, 3};

Curve Loop(1) = {1, 5, 6, 4};
Plane Surface(1) = {1};            // lumen, y > 0
Curve Loop(2) = {-4, 7, 8, -1};
Plane Surface(2) = {2};            // lumen, y < 0
Curve Loop(3) = {2, 9, 10, 3, -6, -5};
Plane Surface(3) = {3};            // cortex, y > 0
Curve Loop(4) = {-3, 11, 12, -2, -8, -7};
Plane Surface(4) = {4};            // cortex, y < 0

Field[1] = MathEval;
Field[1].F = Sprintf(StrCat("%.17g + (%.17g) * min(sqrt(x*x + y*y) / %.17g, 1)",
                            " + (%.17g) * max(sqrt(x*x + y*y) - %.17g, 0)"),
                     h_centre, h_interface - h_centre, alpha_R,
                     (h_free - h_interface) / (1 - alpha_R), alpha_R);
Background Field = 1;

// organoid.fem.mesh tags: INTERFACE=4, FREE=5; LUMEN=1, CORTEX=2.
Physical Curve("interface", 4) = {5, 6, 7, 8};
Physical Curve("free", 5) = {9, 10, 11, 12};
Physical Surface("lumen", 1) = {1, 2};
Physical Surface("cortex", 2) = {3, 4};
