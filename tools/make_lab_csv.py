"""Write a lab-style CSV, as a DAQ exports it, to follow the README walkthrough without a rig.

    python tools/make_lab_csv.py out/walk/lab_run.csv

The signals are the synthetic run of calib.data.synthetic (two thesis-like modes, 25 Hz translational
and 41 Hz rotational, stick-slip 3.49 Hz; seed 0, 6 s at 12.5 kHz): accelerations a1..a8 in g0
("a1x [g0]"), the rod force as "Rod force (N)", the pipe pressure as "Pressure (bar)", a time column
"Time (s)" and a temperature column the import drops. The sensor positions go to a second file,
``<name>_sensors.csv`` (sensor, x [mm], y [mm], z [mm]).
"""
from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from calib.data.channels import ODS_SENSORS
from calib.data.synthetic import generate_synthetic

G0 = 9.80665


def main(path: str) -> int:
    ds, _ = generate_synthetic(seed=0, duration=6.0)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    cols = {"Time (s)": ds.time}
    for s in ODS_SENSORS:
        for a in "xyz":
            cols[f"{s}{a} [g0]"] = ds.column(f"{s}{a}") / G0
    cols["Rod force (N)"] = ds.column("F")
    cols["Pressure (bar)"] = ds.column("p") / 1e5
    cols["Temp (C)"] = np.full(ds.n_samples, 21.5)
    with out.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        w.writerows(zip(*(np.char.mod("%.9g" if name.startswith("Time") else "%.7g", v) for name, v in cols.items())))
    sensors = out.with_name(out.stem + "_sensors.csv")
    with sensors.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["sensor", "x [mm]", "y [mm]", "z [mm]"])
        for s in ODS_SENSORS:
            w.writerow([s] + [f"{1e3 * v:.1f}" for v in ds.info(f"{s}x").position])
    print(f"wrote {out} and {sensors}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1] if len(sys.argv) > 1 else "out/walk/lab_run.csv"))
