"""Fig. mesh: the gmsh mesh of the computational domain (0, 1) x (0, pi) at alpha_R = 0.9,
default resolution (kind "gmsh", meshes/computational.geo).

Writes paper/figures/mesh.png, mesh.pdf and mesh.json (cell counts, h_min, h_max measured
on the mesh, as the max vertex distance per cell in computational coordinates).
Run from the repository root:  /usr/bin/python3 paper/fig_mesh.py
"""
import json
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from organoid.fem import compat  # noqa: E402
from organoid.fem.mesh import (  # noqa: E402
    CORTEX, GMSH_RESOLUTIONS, LUMEN, build_mesh, geo_parameters, triangle_arrays)

ALPHA_R = 0.9
RESOLUTION = "default"
OUT = os.path.join(ROOT, "paper", "figures")
COLOURS = {LUMEN: "#1f77b4", CORTEX: "#d62728"}



def edge_segments(x, cells):
    edges = np.sort(cells[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    edges = np.unique(edges, axis=0)
    return x[edges]


def draw(ax, x, cells, tag, lw):
    for t, colour in COLOURS.items():
        seg = edge_segments(x, cells[tag == t])
        # rasterized: ~10^5 edges would make a huge, slow vector PDF
        ax.add_collection(LineCollection(seg, colors=colour, linewidths=lw, rasterized=True))


def main():
    comm = compat.MPI.COMM_WORLD
    if comm.rank != 0:  # a serial figure: under mpirun only rank 0 works
        return
    om = build_mesh(ALPHA_R, RESOLUTION, "gmsh", comm=compat.MPI.COMM_SELF)
    stats = om.stats()
    x, cells, tag = triangle_arrays(om)
    h = compat.cell_diameters(om.mesh, np.arange(len(cells)))
    data = {
        "kind": "gmsh", "alpha_R": ALPHA_R, "resolution": RESOLUTION,
        "geo_parameters": geo_parameters(om.spec),
        "cells": stats["cells"], "h_min": stats["h_min"], "h_max": stats["h_max"],
        "cells_lumen": int(np.sum(tag == LUMEN)), "cells_cortex": int(np.sum(tag == CORTEX)),
        "h_min_lumen": float(h[tag == LUMEN].min()), "h_min_cortex": float(h[tag == CORTEX].min()),
        "vertices": int(len(x)),
        "measure": "max vertex distance per cell, computational coordinates (X1, X2)",
    }
    os.makedirs(OUT, exist_ok=True)
    with open(os.path.join(OUT, "mesh.json"), "w") as f:
        json.dump(data, f, indent=2)

    n_theta = GMSH_RESOLUTIONS[RESOLUTION]["n_theta"]
    fig, (ax, az) = plt.subplots(1, 2, figsize=(7.0, 5.6),
                                 gridspec_kw=dict(width_ratios=[1.0, 1.25]))
    draw(ax, x, cells, tag, lw=0.15)
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.03, np.pi + 0.03)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$X_1^\mathrm{n}$")
    ax.set_ylabel(r"$X_2^\mathrm{n}$")
    ax.set_title("computational domain")
    # zoom on the interface: the structured cortex and the refined lumen next to it
    x0, x1 = ALPHA_R - 0.06, 1.0
    y0, y1 = 0.0, 48 * np.pi / n_theta
    draw(az, x, cells, tag, lw=0.3)
    az.set_xlim(x0 - 0.002, x1 + 0.002)
    az.set_ylim(y0 - 0.002, y1)
    az.set_aspect("equal")
    az.set_xlabel(r"$X_1^\mathrm{n}$")
    az.set_title("zoom near $X_1^\\mathrm{n} = \\alpha_R$")
    ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="k", lw=0.8))
    fig.suptitle(rf"gmsh mesh, $\alpha_R = {ALPHA_R}$: {stats['cells']} triangles, "
                 rf"$h_\max = {stats['h_max']:.4f}$, $h_\min = {stats['h_min']:.4f}$",
                 fontsize=10)
    fig.tight_layout()
    for ext in ("png", "pdf"):
        fig.savefig(os.path.join(OUT, f"mesh.{ext}"), dpi=300,
                    metadata={"CreationDate": None} if ext == "pdf" else None)
    plt.close(fig)
    print(json.dumps(data))


if __name__ == "__main__":
    main()
