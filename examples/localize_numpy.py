#!/usr/bin/env python3
"""Localize a lidar scan on a georeferenced image from Python, and plot the energy heatmap.

  PYTHONPATH=build/python python3 examples/localize_numpy.py [SCAN MAP HEADING_DEG]

Defaults to the bundled demo scene. Any [N, 4] float32 array (x, y, z, intensity in the sensor
frame) works as the scan: from open3d, a ROS bag or your own reader.
"""
import pathlib
import sys

import ecml

demo = pathlib.Path(__file__).resolve().parents[1] / "data" / "demo"
scan, map_path, heading = (sys.argv[1:4] if len(sys.argv) == 4 else
                           (demo / "scan.bin", demo / "map.tif", (demo / "compass_deg.txt").read_text()))

points = ecml.read_scan(str(scan))                 # numpy float32 [N, 4], no copy
map_ = ecml.Map.open(str(map_path))                # any GDAL raster, onto the 1.83 m/px grid
fix = ecml.Localizer().localize(points, map_, heading_deg=float(heading))
print(f"easting {fix.easting:.1f} northing {fix.northing:.1f} ({fix.crs}), lat {fix.lat:.6f} lon {fix.lon:.6f}, "
      f"heading {fix.heading_deg:.1f} deg, confidence {fix.confidence:.2f}, reliable {fix.reliable} {fix.reasons}")

try:
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit(0)  # no matplotlib: the fix above is the whole answer
x, y = map_.source_to_pixel(fix.x_px, fix.y_px)
plt.imshow(map_.rgb)
plt.imshow(fix.heatmap, alpha=0.5)
plt.plot(x, y, "r+", markersize=14, label="estimate")
plt.legend()
plt.title("ecml: energy over the map (bright = likely)")
plt.show()
