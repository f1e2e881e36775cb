#!/usr/bin/env python3
"""Check a crumple GSD file with the official reader (gsd.hoomd) against expected values.

Usage: check_gsd.py FILE EXPECTED.json

EXPECTED.json (written by tests/gsd_readback.rs) holds
    {"bonds": [[i, j], ...],
     "frames": [{"step": s, "time": t, "r_wall": r, "box": [6 values],
                 "positions": [[x, y, z], ...],     # already rounded to float32
                 "fields": {"name": [one value per bead], ...},
                 "diameter": d or null}, ...]}   # every bead's particles/diameter

Positions, fields, steps and bonds must match exactly; the reader's frame-0 rule supplies the
topology of later frames. Exits 0 when everything matches, 1 with a message on the first
mismatch.
"""

import json
import sys

import numpy as np

import gsd.hoomd
import gsd.version


def main(path, expected_path):
    with open(expected_path) as f:
        expected = json.load(f)
    bonds = np.array(expected["bonds"], dtype=np.uint32).reshape(-1, 2)

    def check(ok, what):
        if not ok:
            print(f"check_gsd: {path}: {what}", file=sys.stderr)
            sys.exit(1)

    with gsd.hoomd.open(path, "r") as traj:
        check(
            len(traj) == len(expected["frames"]),
            f"{len(traj)} frames, expected {len(expected['frames'])}",
        )
        for i, (frame, exp) in enumerate(zip(traj, expected["frames"])):
            at = f"frame {i}"
            check(
                frame.configuration.step == exp["step"],
                f"{at}: configuration/step {frame.configuration.step}, expected {exp['step']}",
            )
            check(frame.configuration.dimensions == 3, f"{at}: dimensions")
            box = np.array(exp["box"], dtype=np.float32)
            check(
                np.array_equal(frame.configuration.box, box),
                f"{at}: box {frame.configuration.box}, expected {box}",
            )

            pos = np.array(exp["positions"], dtype=np.float32).reshape(-1, 3)
            n = len(pos)
            check(frame.particles.N == n, f"{at}: particles/N {frame.particles.N}, expected {n}")
            got = frame.particles.position
            check(got.shape == (n, 3), f"{at}: particles/position has shape {got.shape}")
            check(
                np.array_equal(got, pos),
                f"{at}: particles/position differs by up to {np.max(np.abs(got - pos))}",
            )
            check(list(frame.particles.types) == ["A"], f"{at}: particles/types {frame.particles.types}")
            check(np.all(frame.particles.typeid == 0), f"{at}: particles/typeid not all 0")

            check(frame.bonds.N == len(bonds), f"{at}: bonds/N {frame.bonds.N}, expected {len(bonds)}")
            check(list(frame.bonds.types) == ["sheet"], f"{at}: bonds/types {frame.bonds.types}")
            check(
                np.array_equal(frame.bonds.group, bonds),
                f"{at}: bonds/group differs",
            )
            check(np.all(frame.bonds.typeid == 0), f"{at}: bonds/typeid not all 0")

            for name, values in exp["fields"].items():
                key = "particles/" + name
                check(key in frame.log, f"{at}: no log/{key} (have {sorted(frame.log)})")
                got = np.asarray(frame.log[key])
                want = np.array(values, dtype=np.float64)
                check(
                    got.dtype == np.float64 and np.array_equal(got.ravel(), want),
                    f"{at}: log/{key} differs",
                )
            if exp.get("diameter") is not None:
                d = np.asarray(frame.particles.diameter)
                check(
                    d.shape == (n,) and np.all(d == np.float32(exp["diameter"])),
                    f"{at}: particles/diameter {d[:3]}..., expected {exp['diameter']}",
                )
            for key in ("time", "r_wall"):
                got = np.asarray(frame.log["crumple/" + key]).ravel()
                check(
                    got.dtype == np.float64 and got.shape == (1,) and got[0] == exp[key],
                    f"{at}: log/crumple/{key} {got}, expected {exp[key]}",
                )
    print(f"check_gsd: {path}: {len(expected['frames'])} frames OK (gsd {gsd.version.version})")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    main(sys.argv[1], sys.argv[2])
