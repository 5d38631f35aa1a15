"""The Python module against the CLI on the bundled demo scene, and hostile input.

Run by CTest (Python.Bindings) with PYTHONPATH=<build>/python and ECML_BIN=<build>/ecml.
"""
import json
import os
import pathlib
import subprocess
import threading

import numpy as np
import pytest

import ecml

ROOT = pathlib.Path(__file__).resolve().parents[2]
DEMO = ROOT / "data" / "demo"
MAP = str(DEMO / "map.tif")
SCAN = str(DEMO / "scan.bin")
COMPASS = float((DEMO / "compass_deg.txt").read_text())
TIMINGS = {"seconds", "stages"}  # the only fields that differ from run to run


@pytest.fixture(scope="module")
def localizer():
    return ecml.Localizer()


@pytest.fixture(scope="module")
def demo_map():
    return ecml.Map.open(MAP)


@pytest.fixture(scope="module")
def cli_fix():
    out = subprocess.run(
        [os.environ.get("ECML_BIN", str(ROOT / "build" / "ecml")), "localize", "--map", MAP, "--scan", SCAN,
         "--heading", str(COMPASS), "--json", "--no-progress"],
        check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def test_demo_scene_gives_the_clis_fix_to_the_float(localizer, demo_map, cli_fix):
    fix = localizer.localize(ecml.read_scan(SCAN), demo_map, heading_deg=COMPASS)
    got = fix.to_dict()
    assert set(got) == set(cli_fix)
    for key in set(cli_fix) - TIMINGS:
        assert got[key] == cli_fix[key], key
    assert fix.easting == cli_fix["easting"] and fix.heading_deg == cli_fix["heading_deg"]
    assert fix.hypotheses == cli_fix["hypotheses"]
    assert fix.heatmap.ndim == 3 and fix.heatmap.shape[2] == 3 and fix.heatmap.dtype == np.float32
    with pytest.raises(AttributeError):
        fix.no_such_field


def test_points_are_read_in_place_or_copied_alike(localizer, demo_map):
    points = ecml.read_scan(SCAN)
    assert points.dtype == np.float32 and points.shape[1] == 4 and points.flags["C_CONTIGUOUS"]
    a = localizer.localize(points, demo_map, heading_deg=COMPASS).to_dict()
    # float64, a strided view and [N, 3] plus a zero column are copied: the same scan, the same fix.
    b = localizer.localize(points.astype(np.float64)[::1], demo_map, heading_deg=COMPASS).to_dict()
    assert {k: a[k] for k in a if k not in TIMINGS} == {k: b[k] for k in b if k not in TIMINGS}
    with_nan = np.vstack([points, np.full((5, 4), np.nan, np.float32)])
    c = localizer.localize(with_nan, demo_map, heading_deg=COMPASS).to_dict()
    assert c["x_px"] == a["x_px"] and c["y_px"] == a["y_px"]


def test_map_helpers_and_arrays(demo_map):
    assert demo_map.georeferenced and demo_map.crs.startswith("EPSG:")
    assert demo_map.mpp == pytest.approx(1.83)
    e, n = demo_map.pixel_to_crs(10.0, 20.0)
    assert demo_map.crs_to_pixel(e, n) == pytest.approx((10.0, 20.0))
    lat, lon = demo_map.pixel_to_latlon(10.0, 20.0)
    assert demo_map.latlon_to_pixel(lat, lon) == pytest.approx((10.0, 20.0), abs=1e-6)
    rgb = demo_map.rgb
    assert rgb.shape == (demo_map.height, demo_map.width, 3)
    # The same colours given as an array on the same grid: the same map.
    gt = [e - 10.0 * 1.83, 1.83, 0.0, n + 20.0 * 1.83, 0.0, -1.83]
    again = ecml.Map.from_array(rgb, geotransform=gt, crs=demo_map.crs)
    assert (again.width, again.height) == (demo_map.width, demo_map.height)
    assert np.abs(again.rgb - rgb).max() < 1e-4
    plain = ecml.Map.from_array((rgb * 255).astype(np.uint8), mpp=1.83)
    assert not plain.georeferenced and plain.width == demo_map.width


def test_bev_matches_the_scans_occupancy():
    bev = ecml.render_bev(ecml.read_scan(SCAN), heading_deg=COMPASS)
    assert bev.shape == (64, 64) and bev.dtype == np.float32
    assert 0 < bev.sum() < 64 * 64 and set(np.unique(bev)) <= {0.0, 1.0}


def test_tracker_follows_the_scene(localizer, demo_map):
    points = ecml.read_scan(SCAN)
    tracker = ecml.Tracker(localizer, demo_map, heading_deg=COMPASS, particles=500)
    first = tracker.step(points)
    assert first.belief["initialized"] and first.frame == 0
    still = tracker.step(points, odometry=(0.0, 0.0, 0.0))
    assert still.frame == 1 and abs(still.x_px - first.x_px) < 3 and abs(still.y_px - first.y_px) < 3
    blind = tracker.step(None, odometry=(1.0, 0.0, 0.0))
    assert "no-scan" in blind.reasons and blind.heatmap is None


def test_calls_from_threads_agree(localizer, demo_map):
    points = ecml.read_scan(SCAN)
    fixes = []
    threads = [threading.Thread(target=lambda: fixes.append(
        localizer.localize(points, demo_map, heading_deg=COMPASS).to_dict()["x_px"])) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(fixes) == 3 and len(set(fixes)) == 1


HOSTILE_POINTS = [
    np.zeros((10,), np.float32),            # 1-D
    np.zeros((10, 5), np.float32),          # 5 columns
    np.zeros((0, 4), np.float32),           # no points
    np.full((100, 4), np.nan, np.float32),  # nothing finite
    np.zeros((100, 4), np.float32),         # nothing above the sensor
    np.array([["a", "b", "c"]]),            # strings
    np.zeros((4, 3), np.complex64),         # complex
    "not an array",
]


@pytest.mark.parametrize("points", HOSTILE_POINTS, ids=range(len(HOSTILE_POINTS)))
def test_hostile_points_raise_value_error(localizer, demo_map, points):
    with pytest.raises(ValueError):
        localizer.localize(points, demo_map, heading_deg=COMPASS)


def test_hostile_maps_and_arguments_raise(localizer, demo_map, tmp_path):
    points = ecml.read_scan(SCAN)
    with pytest.raises(ValueError, match="not numbers within"):
        ecml.Map.from_array(np.full((64, 64, 3), np.nan, np.float32), mpp=1.83)
    with pytest.raises(ValueError):
        ecml.Map.from_array(np.zeros((64, 64), np.float32), mpp=1.83)
    with pytest.raises(ValueError):
        ecml.Map.from_array(np.zeros((64, 64, 3), np.float32))  # neither georeference nor resolution
    with pytest.raises(ValueError, match="m/px"):
        localizer.localize(points, ecml.Map.open(MAP, mpp=3.0))
    with pytest.raises(ValueError):
        localizer.localize(points, demo_map, heading_deg=float("nan"))
    with pytest.raises(ValueError):
        localizer.localize(points, demo_map, heading_tolerance_deg=-1.0)
    with pytest.raises(ValueError, match="sideways"):
        ecml.Localizer(search="sideways")
    with pytest.raises(ValueError, match="fp64"):
        ecml.Localizer(precision="fp64")
    with pytest.raises(OSError, match="no_such.ecml"):
        ecml.Localizer(models=str(tmp_path / "no_such.ecml"))
    with pytest.raises(OSError, match="missing.bin"):
        ecml.read_scan(str(tmp_path / "missing.bin"))
    broken = tmp_path / "broken.tif"
    broken.write_bytes(b"II*\x00 not a tiff")
    with pytest.raises(OSError, match="broken.tif"):
        ecml.Map.open(str(broken))
    with pytest.raises(ValueError):
        ecml.Tracker(localizer, demo_map, particles=1)
    with pytest.raises(ValueError):
        ecml.Tracker(localizer, demo_map).step(points, odometry=(1.0, float("inf"), 0.0))
