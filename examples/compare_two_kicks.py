"""Compare two kicks' landing points, and many kicks at once.

Two kicks from the same spot, a high punt and a long, flatter one; then 200 variations of
each with ``pipeline.fly_many`` (the ``trajectory --kicks`` batch) to see how far apart
their landing spots stay.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import pipeline
from pipeline.virtual_tunnel import QUICK_BALANCE, write_demo_campaign

raw = Path(tempfile.mkdtemp()) / "raw"
write_demo_campaign(raw, QUICK_BALANCE, psp=None)
_, table = pipeline.reduce_balance(raw)

kicks = {
    "high punt": dict(speed_mps=25.0, elevation_deg=70.0, pitch_deg=70.0),
    "long kick": dict(speed_mps=28.0, elevation_deg=45.0, pitch_deg=45.0),
}
rng = np.random.default_rng(1)
fig, ax = plt.subplots(figsize=(7.5, 5))
for k, (label, initial) in enumerate(kicks.items()):
    one = pipeline.fly(table, **initial)
    n = 200
    rows = {name: value + rng.normal(0.0, 1.0, n) * spread for (name, value), spread in zip(initial.items(), (0.5, 1.0, 2.0))}
    rows["roll_deg"] = rng.uniform(0.0, 360.0, n)
    many = pipeline.fly_many(table, rows)
    ok = many["status"].values == 0
    ax.scatter(many["landing_x_m"].values[ok], many["landing_y_m"].values[ok], s=4, alpha=0.4, color=f"C{k}", label=f"{label}: {ok.sum()} variations")
    x, y = one.summary["landing_position_m"]
    ax.plot(x, y, "*", ms=14, color=f"C{k}", mec="k", label=f"{label}: range {one.summary['range_m']:.1f} m, hang {one.summary['hang_time_s']:.2f} s")
ax.plot(50.0, 35.0, "k^", label="kick point")
ax.set_xlabel("X_E, down-field [m]")
ax.set_ylabel("Y_E, from the left touch line [m]")
ax.invert_yaxis()
ax.set_aspect("equal")
ax.legend(fontsize=7)
ax.grid(alpha=0.3)
ax.set_title("Landing points of two kicks and of their variations")
fig.tight_layout()
