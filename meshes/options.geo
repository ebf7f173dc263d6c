// Meshing options shared by the organoid .geo sources (Include'd by each of them).
// They are fixed here, not left to the caller's gmsh defaults or config files, so that
// `gmsh -2 <file>.geo` and organoid.fem.mesh produce the same mesh on every run.
General.NumThreads = 1;            // gmsh is deterministic only single-threaded
Mesh.MaxNumThreads1D = 1;
Mesh.MaxNumThreads2D = 1;
Mesh.Algorithm = 6;                // Frontal-Delaunay: good-shaped triangles
Mesh.RandomFactor = 1e-9;
Mesh.ElementOrder = 1;
Mesh.RecombineAll = 0;             // triangles only
Mesh.Smoothing = 1;
Mesh.MeshSizeFromPoints = 0;       // element sizes come from the background field alone
Mesh.MeshSizeFromCurvature = 0;
Mesh.MeshSizeExtendFromBoundary = 0;
Mesh.MeshSizeFactor = 1;
Mesh.MeshSizeMin = 0;
Mesh.MeshSizeMax = 1e22;
Mesh.SaveAll = 0;                  // write only the physical groups (the organoid tags)
