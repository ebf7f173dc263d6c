"""Fig. comp_domain: the polar map g(X) = (X1 cos X2, X1 sin X2) from the computational
domain Omega_n = (0, 1) x (0, pi) to the reference half disk Omega_0 (lengths over R_o).

A coarse gmsh mesh (kind "gmsh", alpha_R = 0.9) is drawn in both coordinates, lumen and
cortex coloured; mesh edges are mapped with sub-sampling so that their images are the true
curves (X1 = const maps to arcs).  Writes paper/figures/comp_domain.png and .pdf.
Run from the repository root:  /usr/bin/python3 paper/fig_comp_domain.py
"""
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.patches import ConnectionPatch, Patch  # noqa: E402

from organoid.fem import compat  # noqa: E402
from organoid.fem.mesh import CORTEX, LUMEN, build_mesh, triangle_arrays  # noqa: E402

ALPHA_R = 0.9
FILL = {LUMEN: "#aec7e8", CORTEX: "#ff9896"}
EDGE = {LUMEN: "#1f77b4", CORTEX: "#d62728"}
N_SUB = 12  # samples per mapped edge


def g(X):
    return np.stack([X[..., 0] * np.cos(X[..., 1]), X[..., 0] * np.sin(X[..., 1])], axis=-1)



def sampled_edges(x, cells):
    """(n_edges, N_SUB + 1, 2) points along each mesh edge, in computational coordinates."""
    edges = np.unique(np.sort(cells[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
    s = np.linspace(0.0, 1.0, N_SUB + 1)[None, :, None]
    return x[edges[:, 0]][:, None, :] * (1 - s) + x[edges[:, 1]][:, None, :] * s


def sampled_cells(x, cells):
    """Closed boundary polygon of each cell, sub-sampled, in computational coordinates."""
    s = np.linspace(0.0, 1.0, N_SUB, endpoint=False)[None, :, None]
    sides = [x[cells[:, i]][:, None, :] * (1 - s) + x[cells[:, (i + 1) % 3]][:, None, :] * s
             for i in range(3)]
    return np.concatenate(sides, axis=1)


def draw(ax, x, cells, tag, mapped):
    f = g if mapped else (lambda X: X)
    for t in (LUMEN, CORTEX):
        c = cells[tag == t]
        ax.add_collection(PolyCollection(f(sampled_cells(x, c)), facecolors=FILL[t],
                                         edgecolors="none"))
        ax.add_collection(LineCollection(f(sampled_edges(x, c)), colors=EDGE[t],
                                         linewidths=0.35))


def main():
    comm = compat.MPI.COMM_WORLD
    if comm.rank != 0:  # a serial figure: under mpirun only rank 0 works
        return
    om = build_mesh(ALPHA_R, "coarse", "gmsh", comm=compat.MPI.COMM_SELF)
    x, cells, tag = triangle_arrays(om)

    fig, (ax, ay) = plt.subplots(1, 2, figsize=(8.0, 4.0),
                                 gridspec_kw=dict(width_ratios=[1.0, 2.1], wspace=0.45))
    draw(ax, x, cells, tag, mapped=False)
    ax.set_xlim(-0.05, 1.05)
    ax.set_ylim(-0.1, np.pi + 0.1)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$X_1^\mathrm{n} = R/R_\mathrm{o}$")
    ax.set_ylabel(r"$X_2^\mathrm{n} = \Theta$")
    ax.set_yticks([0, np.pi / 2, np.pi], ["0", r"$\pi/2$", r"$\pi$"])
    ax.set_xticks([0, 1])
    ax.text(ALPHA_R, np.pi + 0.12, r"$\alpha_R$", ha="center", va="bottom", fontsize=9)
    ax.set_title(r"$\Omega_\mathrm{n}$", pad=14)

    draw(ay, x, cells, tag, mapped=True)
    ay.set_xlim(-1.05, 1.05)
    ay.set_ylim(-0.05, 1.05)
    ay.set_aspect("equal")
    ay.set_xlabel(r"$X/R_\mathrm{o}$")
    ay.set_ylabel(r"$Y/R_\mathrm{o}$")
    ay.yaxis.set_label_position("right")
    ay.yaxis.tick_right()
    ay.set_title(r"$\Omega_0$ (upper half)")

    # corresponding boundaries, same colour on both sides; X1 = 0 collapses to the origin
    theta = np.linspace(0.0, np.pi, 200)
    lines = [  # (computational curve, label)
        (np.array([[0.0, 0.0], [0.0, np.pi]]), "k", r"centre $X_1^\mathrm{n}=0$"),
        (np.array([[0.0, 0.0], [1.0, 0.0]]), "#2ca02c", r"$X_2^\mathrm{n}=0$"),
        (np.array([[0.0, np.pi], [1.0, np.pi]]), "#9467bd", r"$X_2^\mathrm{n}=\pi$"),
        (np.stack([np.ones_like(theta), theta], axis=1), "#8c564b", r"free $X_1^\mathrm{n}=1$"),
    ]
    for X, colour, label in lines:
        ax.plot(X[:, 0], X[:, 1], color=colour, lw=2.2, solid_capstyle="butt", label=label)
        Y = g(X)
        if np.ptp(Y, axis=0).max() < 1e-12:
            ay.plot(Y[:1, 0], Y[:1, 1], "o", color=colour, ms=5, zorder=5)
        else:
            ay.plot(Y[:, 0], Y[:, 1], color=colour, lw=2.2, solid_capstyle="butt")
    handles = [Patch(facecolor=FILL[LUMEN], edgecolor=EDGE[LUMEN], label="lumen"),
               Patch(facecolor=FILL[CORTEX], edgecolor=EDGE[CORTEX], label="cortex")]
    handles += ax.get_legend_handles_labels()[0]
    fig.legend(handles=handles, loc="lower center", ncol=6, fontsize=8, frameon=False)
    fig.subplots_adjust(left=0.08, right=0.92, bottom=0.2, top=0.88)
    # the map g, drawn across the gap between the panels
    pa, pb = ax.get_position(), ay.get_position()
    y_mid = 0.5 * (pb.y0 + pb.y1)
    fig.add_artist(ConnectionPatch(xyA=(pa.x1 + 0.02, y_mid), xyB=(pb.x0 - 0.02, y_mid),
                                   coordsA="figure fraction", coordsB="figure fraction",
                                   arrowstyle="-|>", mutation_scale=14, lw=1.2, color="k"))
    fig.text(0.5 * (pa.x1 + pb.x0), y_mid + 0.03, r"$\mathbf{g}$", fontsize=13,
             ha="center", va="bottom")
    out = os.path.join(ROOT, "paper", "figures")
    os.makedirs(out, exist_ok=True)
    for ext in ("png", "pdf"):
        fig.savefig(os.path.join(out, f"comp_domain.{ext}"), dpi=300,
                    metadata={"CreationDate": None} if ext == "pdf" else None)
    plt.close(fig)


if __name__ == "__main__":
    main()
