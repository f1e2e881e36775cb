#!/usr/bin/env python3
"""How the ridge network's numbers move when each threshold of `crumple ridges` is halved and
doubled (docs/ridges.md): N, mean length, l0 and B of the log-normal, gamma, E_B/E_S and eps of
each given state, one row per (state, option, factor), as CSV on stdout.

    python3 bench/ridge_sensitivity.py [--bin target/release/crumple] STATE... > sensitivity.csv

Each STATE is read with its run's config.toml (as `crumple ridges` does). Needs only the
standard library.
"""
import argparse
import csv
import json
import subprocess
import sys
import tempfile

# Option flag, its default (as `crumple ridges --help` shows it), whether it is an integer.
OPTIONS = [
    ("--smooth", 2, True),
    ("--depth-deg", 1.0, False),
    ("--merge-deg", 6.0, False),
    ("--min-facet", 12, True),
    ("--ridge-deg", 6.0, False),
    ("--max-gap", 4.0, False),
    ("--max-turn-deg", 30.0, False),
    ("--kink-deg", 45.0, False),
    ("--bridge-deg", 3.0, False),
    ("--min-length", 2.0, False),
    ("--band", 2.0, False),
]


def run(binary, state, extra):
    with tempfile.TemporaryDirectory() as out:
        cmd = [binary, "ridges", state, "--json", "--no-d2", "--no-figures", "--out", out] + extra
        res = subprocess.run(cmd, capture_output=True, text=True, check=True)
        return json.loads(res.stdout)[0]


def est(s, key):
    v = s.get(key)
    return v["value"] if isinstance(v, dict) else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default="target/release/crumple")
    ap.add_argument("states", nargs="+")
    a = ap.parse_args()
    w = csv.writer(sys.stdout, lineterminator="\n")
    w.writerow(["state", "step", "option", "factor", "value", "n_ridges", "mean_length", "l0", "b",
                "gamma", "e_bend_over_e_stretch", "e_per_length"])
    for st in a.states:
        cases = [(None, 1.0, None)]
        for flag, default, integer in OPTIONS:
            for f in (0.5, 2.0):
                v = default * f
                v = max(0, int(round(v))) if integer else v
                cases.append((flag, f, v))
        for flag, f, v in cases:
            extra = [] if flag is None else [f"{flag}={v}"]
            s = run(a.bin, st, extra)
            w.writerow([st, s["step"], flag or "defaults", f, "" if v is None else v, s["n_ridges"],
                        f"{s['mean_length']:.3f}", f"{est(s, 'l0'):.3f}", f"{est(s, 'b'):.3f}",
                        f"{est(s, 'gamma'):.3f}", f"{s['e_bend_over_e_stretch']:.3f}",
                        f"{s['e_per_length']:.2f}"])
            sys.stdout.flush()


if __name__ == "__main__":
    main()
