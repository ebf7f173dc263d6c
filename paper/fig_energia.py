"""Fig. energia: E_th/E_num vs g (alpha_gamma = 0 (a), 0.5 (b); alpha_R = 0.9), with the Stroh
threshold marked.  E_th: base-state energy on the half domain (organoid.base); E_num: the
FE total energy.  Below the threshold the ratio is 1 up to the discretisation error."""
import sys

import _postbuckling as pb


def plot(data, quick):
    plt, fig, panels = pb.panels(data)
    rows = []
    for ax, letter, ag, obs, info in panels:
        g_cr = info["stroh"]["g_cr"]
        keep = obs["energy_num"] != 0  # g = 1 with alpha_gamma = 0: both energies vanish
        ratio = obs["energy_th"][keep] / obs["energy_num"][keep]
        ax.plot(obs["g"][keep], ratio, ".-", ms=3, label="FE")
        ax.plot([g_cr], [1.0], "s", color="tab:orange", ms=8,
                label=f"Stroh $g_{{cr}}$ = {g_cr:.4f}")
        ax.set_xlim(max(1.0, g_cr - 0.15), max(obs["g"][-1], g_cr) + 0.02)
        sel = obs["g"][keep] >= max(1.0, g_cr - 0.15)
        top = max(ratio[sel].max(), 1.0)
        ax.set_ylim(1 - 0.1 * (top - 1) - 1e-6, top + 0.1 * (top - 1) + 1e-6)
        ax.set_xlabel("$g$")
        ax.set_ylabel(r"$E_\mathrm{th}/E_\mathrm{num}$")
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.set_title(pb.panel_title(letter, ag), fontsize=9)
        ax.legend(fontsize=8, loc="upper left")
        rows += [(ag, g, et, en) for g, et, en in
                 zip(obs["g"], obs["energy_th"], obs["energy_num"])]
    pb.write_table("energia", quick, ("alpha_gamma", "g", "energy_th", "energy_num"), rows)
    pb.save(fig, "energia", quick)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(pb.figure_main(plot))
