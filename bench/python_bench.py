#!/usr/bin/env python3
"""What the Python module costs over the CLI, and whether it copies a scan.

  PYTHONPATH=build/python python3 bench/python_bench.py [--build build] [--repeats 10]

1. Query time on the bundled demo scene: ecml.Localizer.localize (heatmap=False, the map loaded
   once) against `ecml localize --batch`, whose per-frame time is the difference between a
   manifest of 1 + R frames and one of 1 (model loading cancels out).
2. Zero copy: the resident memory added and the time of ecml.render_bev on a 1 M-point float32
   [N, 4] array (read in place) against float64 points (copied: 16 MB as float32, 16 MB as the
   library's points), each in a process of its own.
Prints one JSON object; name the CPU with every figure you quote.
"""
import argparse
import json
import os
import pathlib
import platform
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
DEMO = ROOT / "data" / "demo"


def cli_per_frame(ecml_bin, repeats, heading):
    def run(frames):
        with tempfile.TemporaryDirectory() as d:
            manifest = pathlib.Path(d) / "frames.csv"
            manifest.write_text("map,scan,heading_deg\n" +
                                f"{DEMO / 'map.tif'},{DEMO / 'scan.bin'},{heading}\n" * frames)
            start = time.perf_counter()
            subprocess.run([ecml_bin, "localize", "--batch", str(manifest), "--no-progress"], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            return time.perf_counter() - start
    one, many = run(1), run(1 + repeats)
    return (many - one) / repeats


def python_per_call(repeats, heading):
    import ecml
    localizer, map_ = ecml.Localizer(), ecml.Map.open(str(DEMO / "map.tif"))
    points = ecml.read_scan(str(DEMO / "scan.bin"))
    localizer.localize(points, map_, heading_deg=heading, heatmap=False)  # warm
    start = time.perf_counter()
    for _ in range(repeats):
        localizer.localize(points, map_, heading_deg=heading, heatmap=False)
    return (time.perf_counter() - start) / repeats


PEAK = """
import resource, sys, time, numpy as np, ecml
rng = np.random.default_rng(1)
points = rng.random((1_000_000, 4), dtype=np.float32 if sys.argv[1] == "float32" else np.float64)  # made in place
points *= 100
points -= 50
points[:, 2] = 1
def resident_mb():  # freed blocks stay resident (the module keeps them for reuse): copies show
    return int(open("/proc/self/statm").read().split()[1]) * resource.getpagesize() / 2**20
ecml.render_bev(points[:1000], 30.0)  # the renderer's own first-use memory
before = resident_mb()
start = time.perf_counter()
for _ in range(5): ecml.render_bev(points, 30.0)
seconds = (time.perf_counter() - start) / 5
print(resident_mb() - before, seconds)
"""


def zero_copy():
    out = {}
    for dtype in ("float32", "float64"):
        mb, seconds = subprocess.run([sys.executable, "-c", PEAK, dtype], check=True, capture_output=True,
                                     text=True).stdout.split()
        out[dtype] = {"resident_growth_mb": float(mb), "render_bev_s": float(seconds)}
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--build", default=str(ROOT / "build"))
    parser.add_argument("--repeats", type=int, default=10)
    a = parser.parse_args()
    heading = float((DEMO / "compass_deg.txt").read_text())
    cli = cli_per_frame(os.path.join(a.build, "ecml"), a.repeats, heading)
    py = python_per_call(a.repeats, heading)
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")),
               platform.machine())
    print(json.dumps({"cpu": cpu, "threads": os.cpu_count(), "repeats": a.repeats,
                      "cli_batch_s_per_frame": cli, "python_s_per_call": py,
                      "python_overhead": py / cli - 1, "zero_copy_1m_points": zero_copy()}, indent=1))


if __name__ == "__main__":
    main()
