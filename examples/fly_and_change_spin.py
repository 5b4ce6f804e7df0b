"""Fly the paper's Fig. 10 kick, then the same kick with other spin rates.

``pipeline.fly`` takes a table (a Dataset or a path), a kick (a file, a mapping, or nothing
for the paper's kick) and ``[initial]`` values to change.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

import pipeline
from pipeline.virtual_tunnel import QUICK_BALANCE, write_demo_campaign

raw = Path(tempfile.mkdtemp()) / "raw"
write_demo_campaign(raw, QUICK_BALANCE, psp=None)
_, table = pipeline.reduce_balance(raw)

flight = pipeline.fly(table)  # the paper's kick: hang time about 4.2 s, max height 21.2 m
print({k: flight.summary[k] for k in ("hang_time_s", "max_height_m", "lateral_deviation_m")})

fig, (side, top) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True)
for spin in (0.25, 0.5, 1.0, 2.0):
    f = pipeline.fly(table, spin_rev_s=spin)
    x, y, z = f.history["position"].values.T
    side.plot(x, -z, label=f"{spin:g} rev/s: hang {f.summary['hang_time_s']:.2f} s")
    top.plot(x, y, label=f"{spin:g} rev/s: lateral {f.summary['lateral_deviation_m']:+.2f} m")
side.set_ylabel("height -Z_E [m]")
top.set_ylabel("Y_E [m]")
top.set_xlabel("down-field X_E [m]")
side.set_title("The Fig. 10 kick at four spin rates")
for ax in (side, top):
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
fig.tight_layout()
