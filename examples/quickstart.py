"""trilimb from Python in one page.

    bash scripts/setup-python.sh            # once: .venv with the package
    .venv/bin/python examples/quickstart.py

1. Fig 4's asymmetric joint: its equilibria under balanced co-contraction.
2. A sweep of the co-contraction a = aA = aB: how many equilibria at each a,
   and the pitchfork where one becomes three, from numerical continuation.
3. Exp 2's limb under extreme co-contraction: the share of starting postures
   that ends in each of its stable postures (Monte Carlo, 95 % intervals).

With matplotlib installed it also draws the sweep (quickstart.png).
"""

import trilimb

# 1. Equilibria of Fig 4's joint at aA = aB = 0.5 (paper: 76°, 180°, 284°).
fig4 = trilimb.scenario("fig4")
eq = trilimb.equilibria(fig4, condition="balanced")
print(f"{fig4.title}")
for e in eq["equilibria"]:
    print(f"  {e['angles_deg'][0]:7.2f}°  {e['stability']}")

# 2. Sweep the co-contraction: one condition per level, the same limb.
levels = [round(0.02 * k, 2) for k in range(1, 26)]
conditions = "".join(
    f'\n[[conditions]]\nname = "a{a}"\naA = {a}\naB = {a}\n' for a in levels
)
limb = fig4.text.split("[[conditions]]")[0]
sweep = trilimb.Scenario.from_toml(limb + conditions, "fig4-sweep")
counts = [
    (a, len(r["equilibria"]))
    for a, r in zip(levels, trilimb.equilibria(sweep)["conditions"])
]
print("equilibria per co-contraction level:")
print("  " + "  ".join(f"{a:.2f}:{n}" for a, n in counts))
(branch_point,) = trilimb.continuation(fig4)["branch_points"]
print(
    f"branch point (continuation): a = {branch_point['a']:.4f} "
    f"at {branch_point['angles_deg'][0]:.1f}° (paper: 0.17)"
)

# 3. Exp 2's basins under extreme co-contraction.
basins = trilimb.basins("exp2", "extreme", grid=0, samples=2000)
print("Exp 2, extreme co-contraction: share of starts ending in each posture")
for share, attractor in zip(basins["monte_carlo"]["shares"], basins["attractors"]):
    lo, hi = share["ci95"]
    angles = ", ".join(f"{x:.0f}" for x in attractor["theta_deg"])
    print(f"  {share['outcome']:<4} [{angles}]°  {share['share']:.3f}  ({lo:.3f}–{hi:.3f})")
for share in basins["monte_carlo"]["shares"][len(basins["attractors"]):]:
    print(f"  {share['outcome']:<4} {share['share']:.3f}")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("(matplotlib is not installed: no plot)")
else:
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.step([a for a, _ in counts], [n for _, n in counts], where="mid")
    ax.axvline(branch_point["a"], ls="--", color="grey", label="branch point")
    ax.set(xlabel="co-contraction a = aA = aB", ylabel="equilibria", title="Fig 4's joint")
    ax.legend()
    fig.tight_layout()
    fig.savefig("quickstart.png", dpi=120)
    print("wrote quickstart.png")
