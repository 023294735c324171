"""After a run was killed (SIGKILL) while writing its trajectory: open the
file with h5py and print how many frames read back whole, frame by frame.

usage: check_killed.py PATH

Prints "readable F steps S0 S1 ..." (the steps of the readable frames) and
exits 0 if the file opens; exits 1 if h5py cannot open it.
"""
import sys

import h5py

try:
    h = h5py.File(sys.argv[1], "r")
except Exception as e:  # noqa: BLE001 - any failure to open is the failure
    print(f"check_killed: cannot open: {e}", file=sys.stderr)
    sys.exit(1)
with h:
    t = h["particles/trajectory"]
    steps = t["position/step"]
    n = t["position/value"].shape[0]
    ok = []
    for k in range(n):
        try:
            for el in ("position", "velocity", "image"):
                t[el]["value"][k]
                t[el]["step"][k]
            t["box/edges/value"][k]
            ok.append(int(steps[k]))
        except Exception:  # noqa: BLE001
            break
    print("readable", len(ok), "steps", *ok)
