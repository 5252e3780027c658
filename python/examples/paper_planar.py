"""The paper's simulation (Section V-A, Table I) from Python: the planar 6-DOF robot with
five priority levels, run with each of the three laws, and the level energies S_i plotted
(the paper's Fig. 6).

    python python/examples/paper_planar.py [OUTPUT.png]

The classical law's level energies rise (it generates energy on the subtask levels); with
local tanks no level's energy ever rises above its start; with the global tank the total
does not, though single levels may.
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import strata_control as sc  # noqa: E402

scenario = sc.Scenario.load("paper-sim")
print(f"{scenario.name}: {scenario.description}")
levels = scenario.level_names
fig, axes = plt.subplots(1, 3, figsize=(14, 4), sharey=True)
for ax, law in zip(axes, ["classical", "local", "global"]):
    run = sc.simulate(scenario, controller=law)          # continuous mode, as the paper
    for i, name in enumerate(levels, start=1):
        ax.plot(run["t"], run[f"level_{i}"], label=f"S{i} ({name})")
    gen = run.summary["energy_generated_above_noise"]
    print(f"{law:9s}: energy generated {gen:.3e} J, final errors "
          + ", ".join(f"{lv['final_error']:.3g}" for lv in run.summary["levels"]))
    ax.set_title(f"{law} (generated {gen:.2g} J)")
    ax.set_xlabel("t (s)")
    ax.grid(alpha=0.3)
axes[0].set_ylabel("level energy S_i (J)")
axes[0].set_yscale("log")
axes[0].set_ylim(1e-12, 20.0)
axes[-1].legend(fontsize=8)
fig.tight_layout()
out = sys.argv[1] if len(sys.argv) > 1 else "paper_level_energies.png"
fig.savefig(out, dpi=120)
print(f"wrote {out}")
