"""A small sweep: the brachiation robot's body mass, three values, one seed each, on one
worker; each row is one run's metrics (results.csv in the output folder)."""

import sys

import cablesim

if __name__ == "__main__":  # the local pool spawns processes: keep the guard
    out = sys.argv[1] if len(sys.argv) > 1 else "runs/example-sweep"
    result = cablesim.sweep(
        "brachiation-traverse",
        vary={"plant.body_mass": [2.7, 3.0, 3.3]},
        settings={"controller.replan": "off"},
        duration=4.0,
        out=out,
        workers=1,
    )
    for row in result.rows:
        print(f"body mass {row['plant.body_mass']} kg: {row['grasps']} grasps, health {row['health']}")
    print(f"table: {', '.join(result.summary['tables'])}")
