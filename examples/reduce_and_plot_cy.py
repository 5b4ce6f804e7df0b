"""Reduce a campaign in memory and plot C_Y against the lace angle (the paper's Fig. 2).

The virtual tunnel writes a small campaign (four angles of attack, sigma every 30 deg)
into a temporary folder; point ``raw`` at your own campaign folder instead.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

import pipeline
from pipeline.virtual_tunnel import QUICK_BALANCE, write_demo_campaign

raw = Path(tempfile.mkdtemp()) / "raw"
write_demo_campaign(raw, QUICK_BALANCE, psp=None)

runs, table = pipeline.reduce_balance(raw)  # nothing is written
print(f"{runs.sizes['run']} wind-on runs, table {table['CY'].shape} (alpha x sigma)")

fig, ax = plt.subplots(figsize=(7, 4.5))
for alpha in table["alpha"].values:
    row = table.sel(alpha=alpha)
    ax.errorbar(row["sigma"], row["CY"], yerr=row["CY_std_error"], marker="o", ms=3, capsize=2, label=f"alpha {alpha:g} deg")
ax.set_xlabel("lace angle sigma [deg]")
ax.set_ylabel("side-force coefficient C_Y [1]")
ax.set_title("C_Y against sigma: four cycles per turn at alpha 90 deg (the seams)")
ax.legend(fontsize=8)
ax.grid(alpha=0.3)
fig.tight_layout()
