"""Fig. ampiezza: amplitude delta_r of the free-boundary pattern vs g, with the Stroh
threshold marked (orange square), for alpha_gamma = 0 (a) and 0.5 (b); alpha_R = 0.9."""
import sys

import run_postbuckling as rp


def plot(data, quick):
    plt, fig, panels = rp.panels(data)
    rows = []
    for ax, letter, ag, obs, info in panels:
        g_cr = info["stroh"]["g_cr"]
        ax.plot(obs["g"], obs["delta_r"], ".-", ms=3, label="FE")
        ax.plot([g_cr], [0.0], "s", color="tab:orange", ms=8,
                label=f"Stroh $g_{{cr}}$ = {g_cr:.4f}")
        lo = max(1.0, g_cr - 0.15)
        ax.set_xlim(lo, max(obs["g"][-1], g_cr) + 0.02)
        ax.set_xlabel("$g$")
        ax.set_ylabel(r"$\Delta r$")
        ax.set_title(rp.panel_title(letter, ag) + f", {info['element']}, {info['mesh']['kind']} "
                     f"{info['mesh']['resolution']}", fontsize=9)
        ax.legend(fontsize=8, loc="upper left")
        rows += [(ag, g, d) for g, d in zip(obs["g"], obs["delta_r"])]
    rp.write_table("ampiezza", quick, ("alpha_gamma", "g", "delta_r"), rows)
    rp.save(fig, "ampiezza", quick)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(rp.figure_main(plot))
