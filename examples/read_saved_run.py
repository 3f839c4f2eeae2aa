"""Read a saved run folder back (``cablesim run ... --out FOLDER`` or ``cablesim.run(out=...)``):
its metrics, its trace arrays and its events, and the compiled model it ran."""

import sys
from pathlib import Path

import mujoco

import cablesim

folder = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/example-saved")
if not (folder / "trace.npz").exists():
    cablesim.run("brachiation-sim2", duration=4.0, out=folder)  # its first grasp comes at 3.6 s

run = cablesim.load_run(folder)
print(f"scenario {run.info['scenario']}, controller {run.info['controller']}, health {run.health['status']}")
print(f"grasps {run.metrics['grasps']}, time to the first {run.metrics['time_to_first_grasp_s']:.3f} s")
print(f"trace columns: {', '.join(sorted(k for k in run.trace if not k.startswith('event_')))}")
events = [(str(k), float(t)) for k, t in zip(run.trace["event_kind"], run.trace["event_t"], strict=True)]
print(f"events: {events}")
model = mujoco.MjModel.from_xml_path(str(folder / "model.xml"))  # no cablesim needed for this
print(f"model.xml: {model.nbody} bodies, timestep {model.opt.timestep} s")
