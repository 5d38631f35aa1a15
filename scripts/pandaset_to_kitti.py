#!/usr/bin/python3
"""Export a PandaSet sequence to the KITTI raw layout that ecml reads.

PandaSet (https://pandaset.org, devkit: github.com/scaleapi/pandaset-devkit) stores each lidar
sweep as a gzipped pickled pandas DataFrame `lidar/NN.pkl.gz` with columns x, y, z (metres, WORLD
frame), i (intensity 0..255), t (seconds), d (0 = Pandar64 spinning lidar, 1 = PandarGT front
lidar). This script writes

    OUT/velodyne_points/data/NNNNNNNNNN.bin   float32 x, y, z, reflectance (sensor frame)
    OUT/velodyne_points/timestamps.txt        "YYYY-MM-DD HH:MM:SS.fffffffff" (UTC)
    OUT/oxts/data/NNNNNNNNNN.txt              30 OXTS fields (KITTI dataformat.txt order)
    OUT/oxts/timestamps.txt

Conventions (what this converter assumes; check them against your data):
  * lidar/poses.json holds, per frame, the lidar pose in the world frame: position {x, y, z}
    and heading {w, x, y, z}, a unit quaternion rotating lidar coordinates into world
    coordinates: p_world = R(q) p_lidar + position (pandaset-devkit geometry.py,
    _heading_position_to_mat; its lidar_points_to_ego applies the inverse). Points are moved
    back with p_lidar = R(q)^T (p_world - position).
  * PandaSet's lidar (ego) frame has x to the right, y forward, z up (as the devkit and
    OpenPCDet's PandaSet loader state). KITTI's Velodyne frame has x forward, y left, z up, so
    x_kitti = y_pandaset, y_kitti = -x_pandaset, z_kitti = z_pandaset.
  * The world frame is taken as local ENU (x east, y north, z up), rotated by
    --world-yaw-deg (the angle from east to the world +x axis, counter-clockwise; default 0).
    The script compares the direction of travel in the world frame with the one in
    meta/gps.json and warns when they disagree by more than 5 degrees.
  * OXTS: lat, lon, alt = gps.json lat, long, height. yaw is the direction of the vehicle's
    forward axis (KITTI +x) in ENU: 0 = east, counter-clockwise positive, radians; roll and pitch
    follow KITTI (roll positive = left side up, pitch positive = front down), from the same
    rotation. ve, vn = gps.json xvel, yvel (taken as east, north m/s); vf, vl are that velocity
    in the vehicle frame; vu, accelerations, angular rates and accuracies are 0 (unknown), and so
    are the five status integers (no OXTS unit was involved).
  * Reflectance is intensity / 255 (KITTI's 0..1 scale) unless --raw-intensity.
"""
import argparse
import json
import math
import os
import sys
import tempfile
import time
from decimal import Decimal

import numpy as np

PROG = "pandaset_to_kitti"


class ConversionError(Exception):
    pass


def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        raise ConversionError("file %s: does not exist" % path)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ConversionError("file %s: is not valid JSON (%s)" % (path, e))


def write_atomically(path, data):
    """Writes bytes to `path` via a temporary file in the same folder and a rename."""
    folder = os.path.dirname(path) or "."
    fd, tmp = tempfile.mkstemp(dir=folder, prefix="." + os.path.basename(path) + ".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def quat_to_matrix(w, x, y, z):
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not n > 0:
        raise ValueError("zero quaternion")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


# Columns: KITTI vehicle axes (forward, left, up) expressed in PandaSet lidar axes (right, forward,
# up): forward = (0, 1, 0), left = (-1, 0, 0), up = (0, 0, 1). A row point p maps to p @ K = (y, -x, z).
KITTI_FROM_PANDASET = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def rot_z(angle_rad):
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def seconds_to_ns(seconds):
    """Exact nanoseconds of the decimal text of a JSON number (no float rounding)."""
    return int((Decimal(repr(seconds)) * 1000000000).to_integral_value())


def format_timestamp(ns):
    seconds, frac = divmod(ns, 1000000000)
    return time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(seconds)) + ".%09d" % frac


def pose_of(path, index, pose):
    try:
        p, h = pose["position"], pose["heading"]
        t = np.array([float(p["x"]), float(p["y"]), float(p["z"])])
        r = quat_to_matrix(float(h["w"]), float(h["x"]), float(h["y"]), float(h["z"]))
    except (KeyError, TypeError, ValueError) as e:
        raise ConversionError("file %s: pose %d is not {position: {x, y, z}, heading: {w, x, y, z}} (%s)"
                              % (path, index, e))
    return r, t


def oxts_line(gps, r_enu_vehicle):
    fwd, left, up = r_enu_vehicle[:, 0], r_enu_vehicle[:, 1], r_enu_vehicle[:, 2]
    yaw = math.atan2(fwd[1], fwd[0])
    pitch = math.asin(max(-1.0, min(1.0, -fwd[2])))
    roll = math.atan2(left[2], up[2])
    ve, vn = float(gps.get("xvel", 0.0)), float(gps.get("yvel", 0.0))
    v = np.array([ve, vn, 0.0])
    values = [float(gps["lat"]), float(gps["long"]), float(gps["height"]), roll, pitch, yaw, vn, ve,
              float(v @ fwd), float(v @ left), 0.0]
    values += [0.0] * 14  # ax ay az af al au wx wy wz wf wl wu pos_accuracy vel_accuracy
    return " ".join(repr(float(x)) for x in values) + " 0 0 0 0 0\n"


def travel_heading(xy):
    d = xy[-1] - xy[0]
    return math.atan2(d[1], d[0]) if np.hypot(d[0], d[1]) > 5.0 else None


def check_world_alignment(positions, gps, world_yaw):
    """Warns when the world frame's direction of travel disagrees with the GPS track."""
    lat0 = math.radians(float(gps[0]["lat"]))
    earth = 6378137.0
    en = np.array([[math.radians(float(g["long"]) - float(gps[0]["long"])) * earth * math.cos(lat0),
                    math.radians(float(g["lat"]) - float(gps[0]["lat"])) * earth] for g in gps])
    world = (rot_z(world_yaw) @ np.asarray(positions).T).T[:, :2]
    a, b = travel_heading(world), travel_heading(en)
    if a is None or b is None:
        return
    diff = math.degrees(math.atan2(math.sin(b - a), math.cos(b - a)))
    if abs(diff) > 5.0:
        print("%s: warning: the poses travel %.1f deg away from the GPS track; if the world frame is "
              "not east-north-up, rerun with --world-yaw-deg %.1f" % (PROG, diff, math.degrees(world_yaw) + diff),
              file=sys.stderr)


def convert(args):
    import pandas as pd  # Debian: python3-pandas

    seq = args.sequence
    lidar_dir = os.path.join(seq, "lidar")
    if not os.path.isdir(lidar_dir):
        raise ConversionError("folder %s: has no lidar/ folder (not a PandaSet sequence)" % seq)
    scans = sorted((f for f in os.listdir(lidar_dir) if f.endswith(".pkl.gz")), key=lambda f: (len(f), f))
    if not scans:
        raise ConversionError("folder %s: no .pkl.gz sweeps" % lidar_dir)
    poses_path = os.path.join(lidar_dir, "poses.json")
    stamps_path = os.path.join(lidar_dir, "timestamps.json")
    gps_path = os.path.join(seq, "meta", "gps.json")
    poses, stamps, gps = read_json(poses_path), read_json(stamps_path), read_json(gps_path)
    for name, items in ((poses_path, poses), (stamps_path, stamps), (gps_path, gps)):
        if not isinstance(items, list) or len(items) != len(scans):
            raise ConversionError("file %s: holds %s entries but %s has %d sweeps"
                                  % (name, len(items) if isinstance(items, list) else "no list of",
                                     lidar_dir, len(scans)))
    world_yaw = math.radians(args.world_yaw_deg)
    enu_from_world = rot_z(world_yaw)
    check_world_alignment([[float(p["position"][k]) for k in "xyz"] for p in poses], gps, world_yaw)

    out = args.out
    for sub in ("velodyne_points/data", "oxts/data"):
        os.makedirs(os.path.join(out, sub), exist_ok=True)
    stamp_lines = []
    tty = sys.stderr.isatty()
    for k, name in enumerate(scans):
        path = os.path.join(lidar_dir, name)
        try:
            df = pd.read_pickle(path)
        except Exception as e:  # pickle/gzip errors come in many types
            raise ConversionError("file %s: cannot be read as a gzipped pickled DataFrame (%s)" % (path, e))
        missing = [c for c in ("x", "y", "z", "i") if c not in df.columns]
        if missing:
            raise ConversionError("file %s: lacks columns %s" % (path, ", ".join(missing)))
        if args.lidar != "all" and "d" in df.columns:
            df = df[df["d"] == int(args.lidar)]
        world = df[["x", "y", "z"]].to_numpy(dtype=np.float64)
        r, t = pose_of(poses_path, k, poses[k])
        lidar = (world - t) @ r  # rows: R^T (p - t)
        kitti = lidar @ KITTI_FROM_PANDASET  # rows: (y, -x, z)
        intensity = df["i"].to_numpy(dtype=np.float64)
        if not args.raw_intensity:
            intensity = intensity / 255.0
        data = np.column_stack([kitti, intensity]).astype("<f4")
        frame = "%010d" % k
        write_atomically(os.path.join(out, "velodyne_points", "data", frame + ".bin"), data.tobytes())
        r_enu_vehicle = enu_from_world @ r @ KITTI_FROM_PANDASET
        try:
            line = oxts_line(gps[k], r_enu_vehicle)
        except (KeyError, TypeError, ValueError) as e:
            raise ConversionError("file %s: entry %d is not {lat, long, height, xvel, yvel} (%s)" % (gps_path, k, e))
        write_atomically(os.path.join(out, "oxts", "data", frame + ".txt"), line.encode())
        try:
            stamp_lines.append(format_timestamp(seconds_to_ns(float(stamps[k]))) + "\n")
        except (TypeError, ValueError) as e:
            raise ConversionError("file %s: entry %d is not a time in seconds (%s)" % (stamps_path, k, e))
        if tty:
            print("\r%s: frame %d/%d (%d points)" % (PROG, k + 1, len(scans), len(data)), end="", file=sys.stderr)
    if tty:
        print(file=sys.stderr)
    text = "".join(stamp_lines).encode()
    write_atomically(os.path.join(out, "velodyne_points", "timestamps.txt"), text)
    write_atomically(os.path.join(out, "oxts", "timestamps.txt"), text)
    print("%s: wrote %d frames to %s" % (PROG, len(scans), out), file=sys.stderr)


def main():
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Export a PandaSet sequence (lidar/NN.pkl.gz, lidar/poses.json, lidar/timestamps.json, "
                    "meta/gps.json) to the KITTI raw layout (velodyne_points/, oxts/) in the sensor frame.",
        epilog="Conventions and assumptions are documented at the top of this script.")
    parser.add_argument("sequence", help="PandaSet sequence folder (the one holding lidar/ and meta/)")
    parser.add_argument("out", help="output KITTI drive folder (created if missing)")
    parser.add_argument("--lidar", choices=["0", "1", "all"], default="0",
                        help="which lidar's points to keep: 0 = Pandar64 360-degree (default), 1 = PandarGT "
                             "front-facing, all = both (all end up in the Pandar64 frame)")
    parser.add_argument("--world-yaw-deg", type=float, default=0.0,
                        help="angle from east to the world frame's +x axis, degrees counter-clockwise "
                             "(default 0: the world frame is east-north-up)")
    parser.add_argument("--raw-intensity", action="store_true",
                        help="keep PandaSet intensities 0..255 instead of scaling them to KITTI's 0..1")
    args = parser.parse_args()
    try:
        convert(args)
    except ConversionError as e:
        print("%s: error: %s" % (PROG, e), file=sys.stderr)
        return 1
    except OSError as e:
        print("%s: error: %s" % (PROG, e), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
