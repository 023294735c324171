"""Check a fluctus H5MD trajectory with h5py and (3-D only) MDAnalysis.

usage: check_h5md.py PATH EXPECTED_FRAMES N [--dim D] [--box L,L,L] [--every K]
                     [--dt DT] [--last RAW]

Checks the H5MD 1.1 layout, shapes and dtypes, that the frames are at steps
0, K, 2K, ... with time = step * dt (exactly), that the box is constant, and,
with --last, that the last frame equals RAW bit for bit. RAW is little-endian:
positions (N*D float64), velocities (N*D float64), images (N*D int32), in tag
order. For D = 3 the file is also opened with MDAnalysis' H5MDReader
(convert_units=False); MDAnalysis cannot read 2-D boxes, so D = 2 is h5py only.
Exits non-zero with a message on the first failed check.
"""
import argparse
import sys

import h5py
import numpy as np


def fail(msg):
    print(f"check_h5md: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def expect(cond, msg):
    if not cond:
        fail(msg)


def attr_str(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("path")
    ap.add_argument("frames", type=int)
    ap.add_argument("n", type=int)
    ap.add_argument("--dim", type=int, default=3)
    ap.add_argument("--box", default=None, help="comma-separated edges")
    ap.add_argument("--every", type=int, default=10)
    ap.add_argument("--dt", type=float, default=0.04)
    ap.add_argument("--last", default=None, help="raw file with the last frame")
    a = ap.parse_args()
    nf, n, d = a.frames, a.n, a.dim
    steps = np.arange(nf, dtype=np.int64) * a.every
    times = steps.astype(np.float64) * a.dt

    with h5py.File(a.path, "r") as h:
        h5md = h["h5md"]
        expect(list(h5md.attrs["version"]) == [1, 1], f"h5md/version = {h5md.attrs['version']}")
        expect(attr_str(h5md["creator"].attrs["name"]) == "fluctus", "h5md/creator/name")
        expect(len(attr_str(h5md["creator"].attrs["version"])) > 0, "h5md/creator/version")
        expect(len(attr_str(h5md["author"].attrs["name"])) > 0, "h5md/author/name")

        t = h["particles/trajectory"]
        bx = t["box"]
        expect(int(bx.attrs["dimension"]) == d, f"box/dimension = {bx.attrs['dimension']}, expected {d}")
        boundary = [attr_str(s) for s in bx.attrs["boundary"]]
        expect(boundary == ["periodic"] * d, f"box/boundary = {boundary}")

        sp = t["species"]
        expect(sp.shape == (n,) and sp.dtype == np.int32, f"species {sp.shape} {sp.dtype}")

        for el, dtype, inner in [
            ("position", np.float64, (n, d)),
            ("velocity", np.float64, (n, d)),
            ("image", np.int32, (n, d)),
            ("box/edges", np.float64, (d,)),
        ]:
            g = t[el]
            v = g["value"]
            expect(v.shape == (nf, *inner), f"{el}/value shape {v.shape}, expected {(nf, *inner)}")
            expect(v.dtype == dtype, f"{el}/value dtype {v.dtype}, expected {np.dtype(dtype)}")
            expect(v.maxshape[0] is None, f"{el}/value maxshape {v.maxshape}")
            st, tm = g["step"], g["time"]
            expect(st.dtype.kind == "i", f"{el}/step dtype {st.dtype}")
            expect(tm.dtype == np.float64, f"{el}/time dtype {tm.dtype}")
            expect(np.array_equal(st[:], steps), f"{el}/step = {st[:].tolist()}, expected {steps.tolist()}")
            expect(np.array_equal(tm[:], times), f"{el}/time = {tm[:].tolist()}, expected {times.tolist()}")

        edges = t["box/edges/value"][:]
        if a.box is not None:
            want = np.array([float(x) for x in a.box.split(",")])
            bad = [k for k in range(nf) if not np.array_equal(edges[k], want)]
            expect(not bad, f"box edges of frame {bad[:1]} are {edges[bad[:1]].tolist()}, expected {want.tolist()}")
        pos = t["position/value"][:]
        expect(np.all(pos >= 0) and np.all(pos < edges[:, None, :]), "positions outside the box")

        if a.last is not None:
            raw = open(a.last, "rb").read()
            k = n * d
            expect(len(raw) == k * 20, f"{a.last}: {len(raw)} bytes, expected {k * 20}")
            p = np.frombuffer(raw, "<f8", k, 0).reshape(n, d)
            v = np.frombuffer(raw, "<f8", k, 8 * k).reshape(n, d)
            im = np.frombuffer(raw, "<i4", k, 16 * k).reshape(n, d)
            last = nf - 1
            expect(np.array_equal(pos[last].view(np.uint64), p.view(np.uint64)),
                   "last frame's positions differ from the engine's (bitwise)")
            expect(np.array_equal(t["velocity/value"][last].view(np.uint64), v.view(np.uint64)),
                   "last frame's velocities differ from the engine's (bitwise)")
            expect(np.array_equal(t["image/value"][last], im),
                   "last frame's images differ from the engine's")
    print(f"check_h5md: h5py OK ({nf} frames, N={n}, D={d})")

    if d != 3:
        print("check_h5md: MDAnalysis skipped (it reads 3-D boxes only)")
        return
    import MDAnalysis.coordinates.H5MD as H5MD

    r = H5MD.H5MDReader(a.path, convert_units=False)
    try:
        expect(r.n_frames == nf, f"MDAnalysis n_frames = {r.n_frames}, expected {nf}")
        expect(r.n_atoms == n, f"MDAnalysis n_atoms = {r.n_atoms}, expected {n}")
        ts = r[nf - 1]
        with h5py.File(a.path, "r") as h:
            p = h["particles/trajectory/position/value"][nf - 1]
            v = h["particles/trajectory/velocity/value"][nf - 1]
            box = h["particles/trajectory/box/edges/value"][nf - 1]
        tol = float(np.finfo(np.float32).eps) * float(box.max())
        np.testing.assert_allclose(ts.positions, p, rtol=0, atol=tol)
        np.testing.assert_allclose(ts.velocities, v, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(ts.dimensions, [*box, 90.0, 90.0, 90.0], rtol=1e-6)
        expect(abs(ts.time - times[-1]) <= 1e-6 * max(1.0, times[-1]),
               f"MDAnalysis time {ts.time}, expected {times[-1]}")
        expect(ts.data.get("step") == steps[-1], f"MDAnalysis step {ts.data.get('step')}")
    finally:
        r.close()
    print(f"check_h5md: MDAnalysis OK ({nf} frames, {n} atoms, dimensions {ts.dimensions.tolist()})")


if __name__ == "__main__":
    main()
