"""The gmsh geometry sources (*.geo) of the gmsh mesh kinds, installed as the package data
organoid.meshes (see organoid.fem.mesh).  A package, not a bare data folder, so that editable
installs find it too: their import hook maps packages, not data directories."""
