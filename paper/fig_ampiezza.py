"""Fig. ampiezza: amplitude delta_r of the free-boundary pattern vs g, with the Stroh
threshold marked (orange square), for alpha_gamma = 0 (a) and 0.5 (b); alpha_R = 0.9.
States where the Hessian has an unstable direction are drawn dashed, with open markers."""
import numpy as np
import sys

import _postbuckling as pb


def plot(data, quick):
    plt, fig, panels = pb.panels(data)
    rows = []
    for ax, letter, ag, obs, info in panels:
        g_cr = info["stroh"]["g_cr"]
        stable = obs.get("stable")
        if stable is None or not np.all(np.isfinite(stable)):
            ax.plot(obs["g"], obs["delta_r"], ".-", ms=3, label="FE (stability not computed)")
        else:
            st = stable == 1
            k = int(np.argmin(st)) if not np.all(st) else len(st)
            ax.plot(obs["g"][:k], obs["delta_r"][:k], ".-", ms=3, label="FE, stable")
            if k < len(st):
                ax.plot(obs["g"][k - 1:], obs["delta_r"][k - 1:], "o--", ms=3, mfc="none",
                        color="tab:red", label=f"FE, unstable from g = {obs['g'][k]:.5f}")
        ax.plot([g_cr], [0.0], "s", color="tab:orange", ms=8,
                label=f"Stroh $g_{{cr}}$ = {g_cr:.4f}")
        lo = max(1.0, g_cr - 0.15)
        ax.set_xlim(lo, max(obs["g"][-1], g_cr) + 0.02)
        ax.set_xlabel("$g$")
        ax.set_ylabel(r"$\Delta r$")
        ax.set_title(pb.panel_title(letter, ag) + f", {info['element']}, {info['mesh']['kind']} "
                     f"{info['mesh']['resolution']}", fontsize=9)
        ax.legend(fontsize=8, loc="upper left")
        st = obs.get("stable", np.full(len(obs["g"]), np.nan))
        rows += [(ag, g, d, s) for g, d, s in zip(obs["g"], obs["delta_r"], st)]
    pb.write_table("ampiezza", quick, ("alpha_gamma", "g", "delta_r", "stable"), rows)
    pb.save(fig, "ampiezza", quick)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(pb.figure_main(plot))
