"""Read a fluctus LAMMPS dump with MDAnalysis (format LAMMPSDUMP).

usage: check_dump.py PATH FRAMES N L ID X Y Z

Checks that MDAnalysis reads FRAMES frames of N atoms in a cubic box of edge L,
and that in the first frame the atom with LAMMPS id ID is at (X, Y, Z) (to the
float32 precision MDAnalysis keeps). Exits non-zero with a message on failure.
"""
import sys

import MDAnalysis as mda
import numpy as np


def fail(msg):
    print(f"check_dump: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


path, frames, n, edge, atom_id = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5])
want = np.array([float(v) for v in sys.argv[6:9]])
u = mda.Universe(path, format="LAMMPSDUMP", lammps_coordinate_convention="unscaled")
if len(u.trajectory) != frames:
    fail(f"{len(u.trajectory)} frames, expected {frames}")
if len(u.atoms) != n:
    fail(f"{len(u.atoms)} atoms, expected {n}")
u.trajectory[0]
if not np.allclose(u.dimensions[:3], edge, rtol=1e-6):
    fail(f"box {u.dimensions[:3]}, expected {edge}")
sel = u.atoms[u.atoms.ids == atom_id]
if len(sel) != 1:
    fail(f"no single atom with id {atom_id}")
if not np.allclose(sel.positions[0], want, rtol=1e-6, atol=1e-5):
    fail(f"atom {atom_id} at {sel.positions[0]}, expected {want}")
print(f"check_dump: ok ({frames} frames, {n} atoms)")
