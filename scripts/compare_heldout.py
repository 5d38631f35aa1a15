#!/usr/bin/env python3
"""Compare models on the same held-out protocol waypoints (scripts/heldout_protocol.sh outputs).

Usage: scripts/compare_heldout.py NAME=OUT_DIR [NAME=OUT_DIR ...] [--miss-px 10]

For each place present in every OUT_DIR (PLACE.json written by `ecml train --evaluate-only
--evaluate-json`), prints each model's mean error and misses (error > --miss-px), the misses all
models share and those any model has, and the "most confident model" pick: per waypoint, the
answer of the model whose confidence is highest. When the models miss different waypoints the
pick has fewer misses than any one model: a sign that combining their energies would pay.
The waypoints must be the same (same data, seeds and --waypoints); the script checks the scans.
"""
import argparse
import json
import os
import statistics
import sys


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="NAME=OUT_DIR")
    parser.add_argument("--miss-px", type=float, default=10.0)
    args = parser.parse_args()
    runs = {}
    for spec in args.runs:
        name, sep, folder = spec.partition("=")
        if not sep or not os.path.isdir(folder):
            sys.exit(f"error: {spec}: expected NAME=OUT_DIR with an existing folder")
        runs[name] = folder
    places = sorted(set.intersection(*[{f[:-5] for f in os.listdir(d) if f.endswith(".json")} for d in runs.values()]))
    if not places:
        sys.exit("error: no PLACE.json common to every folder")
    print(f"| place | {' | '.join(runs)} | missed by all | missed by any | most confident pick |")
    print(f"| --- | {' | '.join('---' for _ in runs)} | --- | --- | --- |")
    for place in places:
        frames = {}
        for name, folder in runs.items():
            path = os.path.join(folder, place + ".json")
            with open(path) as f:
                frames[name] = json.load(f)["frames"]
        first = next(iter(frames.values()))
        for name, fr in frames.items():
            if [x["scan"] for x in fr] != [x["scan"] for x in first]:
                sys.exit(f"error: {place}: {name}'s waypoints differ from the first run's (other data or --waypoints?)")
        n = len(first)
        missed = {k: {i for i in range(n) if v[i]["error_px"] > args.miss_px} for k, v in frames.items()}
        picked = [max(frames.values(), key=lambda v: v[i]["confidence"])[i]["error_px"] for i in range(n)]
        cells = [f"{statistics.mean(x['error_px'] for x in v):.2f} px, {len(missed[k])} missed" for k, v in frames.items()]
        pick_missed = sum(e > args.miss_px for e in picked)
        print(f"| {place} ({n}) | {' | '.join(cells)} | {len(set.intersection(*missed.values()))} | "
              f"{len(set.union(*missed.values()))} | {statistics.mean(picked):.2f} px, {pick_missed} missed |")


if __name__ == "__main__":
    main()
