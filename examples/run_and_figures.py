"""Run the cable robot's paper experiment for 2 s, print its tracking figures, write its run
folder (trace.npz, metrics.json, model.xml) and its figures."""

import sys

import cablesim

out = sys.argv[1] if len(sys.argv) > 1 else "runs/example-run"
run = cablesim.run("cable-seed", duration=2.0, settings={"plant.mass": 11.0}, out=out, figures=True)
print(f"settled position RMS {run.metrics['position_rms_settled_m'] * 1e3:.4f} mm")
print(f"tension violations   {run.metrics['tension_violation_ticks']} ticks")
print(f"health               {run.health['status']}")
print(f"ticks                {run.trace['t'].size} (pose columns {run.trace['pose'].shape})")
for path in run.figures:
    print(f"figure               {path}")
