"""Cell and facet tags of every organoid mesh (shared by the energy and the meshes)."""

# facet tags
CENTRE, SYM_BOTTOM, SYM_TOP, INTERFACE, FREE = 1, 2, 3, 4, 5
# cell tags
LUMEN, CORTEX = 1, 2
# physical-group names written to .msh files (the same as in meshes/*.geo)
FACET_NAMES = {CENTRE: "centre", SYM_BOTTOM: "sym_bottom", SYM_TOP: "sym_top",
               INTERFACE: "interface", FREE: "free"}
CELL_NAMES = {LUMEN: "lumen", CORTEX: "cortex"}
