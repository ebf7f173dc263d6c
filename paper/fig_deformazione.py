"""Fig. deformazione: the buckled organoid (full disk by reflection of the half domain),
coloured by the pressure p, for (a) alpha_gamma = 0, g = 1.7556 and (b) alpha_gamma = 0.5,
g = 2.1646 (the paper's values; if Newton stops earlier, the last converged g, as the
title then says).  alpha_R = 0.9."""
import sys

import numpy as np

import _postbuckling as pb


def plot(data, quick):
    plt = pb.mpl()
    from matplotlib.collections import PolyCollection
    fig, axes = plt.subplots(1, 2, figsize=(10, 5))
    for ax, letter, (ag, (_, info, (g, g_paper, cells))) in zip(axes, "ab", sorted(data.items())):
        tri = cells[:, :6].reshape(-1, 3, 2)
        mirror = tri * np.array([1.0, -1.0])
        polys = np.concatenate([tri, mirror])
        p = np.concatenate([cells[:, 6], cells[:, 6]])
        pc = PolyCollection(polys, array=p, cmap="viridis", edgecolors="face", linewidths=0.1)
        ax.add_collection(pc)
        ax.set_aspect("equal")
        lim = 1.05 * np.abs(polys).max()
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.axis("off")
        note = "" if g == g_paper else f" (paper: {g_paper:g}, not reached)"
        ax.set_title(pb.panel_title(letter, ag) + f", $g = {g:.6g}$" + note, fontsize=9)
        fig.colorbar(pc, ax=ax, shrink=0.7, label="pressure $p$")
    pb.save(fig, "deformazione", quick)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(pb.figure_main(plot))
