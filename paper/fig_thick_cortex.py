"""Fig. thick_cortex: cortex thickness at the ridges (blue) and furrows (green) vs g
(alpha_gamma = 0 (a), 0.5 (b); alpha_R = 0.9).  Thickness: distance from the free-surface
point of largest (ridge) / smallest (furrow) current radius to the deformed interface
(organoid.fem.observables)."""
import sys

import _postbuckling as pb


def plot(data, quick):
    plt, fig, panels = pb.panels(data)
    rows = []
    for ax, letter, ag, obs, info in panels:
        g_cr = info["stroh"]["g_cr"]
        sel = obs["g"] >= max(1.0, g_cr - 0.05)
        ax.plot(obs["g"][sel], obs["thickness_ridge"][sel], ".-", ms=3, color="tab:blue",
                label="ridges")
        ax.plot(obs["g"][sel], obs["thickness_furrow"][sel], ".-", ms=3, color="tab:green",
                label="furrows")
        ax.axvline(g_cr, color="tab:orange", lw=0.8, ls="--", label=f"Stroh $g_{{cr}}$")
        ax.set_xlabel("$g$")
        ax.set_ylabel("cortex thickness")
        ax.set_title(pb.panel_title(letter, ag), fontsize=9)
        ax.legend(fontsize=8, loc="upper left")
        rows += [(ag, g, a, b) for g, a, b in
                 zip(obs["g"], obs["thickness_ridge"], obs["thickness_furrow"])]
    pb.write_table("thick_cortex", quick,
                   ("alpha_gamma", "g", "thickness_ridge", "thickness_furrow"), rows)
    pb.save(fig, "thick_cortex", quick)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(pb.figure_main(plot))
