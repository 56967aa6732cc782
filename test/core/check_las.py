#!/usr/bin/env python3
"""An independent reader's look at a LAS file the scanner wrote: laspy (PyPI), not our code.

    check_las.py FILE.las POINTS.csv

POINTS.csv holds the points that were written (x,y,z,intensity,quality,laser_id,time, full
precision). Checks the header (version 1.4, point format 6, the counts, the bounds against the
points laspy reads) and every point: x y z within half the 0.1 mm scale, and each field where
las_file.h says it goes. Then checks that the comparison can fail: the same points with one moved
by 0.2 mm must not pass. Exit status 0 when all holds; 1 with what does not.
"""
import sys

import laspy
import numpy as np

ADJUSTED = 315964800.0 - 18.0 + 1e9  # Unix seconds to adjusted standard GPS time


def problems(las, expected):
    found = []
    n = len(expected["x"])
    h = las.header
    if (h.version.major, h.version.minor) != (1, 4):
        found.append("version %s, not 1.4" % (h.version,))
    if h.point_format.id != 6:
        found.append("point format %d, not 6" % h.point_format.id)
    if h.point_count != n or len(las.points) != n:
        found.append("%d points in the header, %d read, %d written" % (h.point_count, len(las.points), n))
        return found
    if h.number_of_points_by_return[0] != n:
        found.append("first returns %d, not %d" % (h.number_of_points_by_return[0], n))
    if not np.allclose(h.scales, 1e-4, rtol=0, atol=1e-15):
        found.append("scales %s, not 0.0001" % (h.scales,))
    xyz = np.vstack([np.asarray(las.x), np.asarray(las.y), np.asarray(las.z)])
    if n:
        if np.abs(h.mins - xyz.min(axis=1)).max() > 1e-9 or np.abs(h.maxs - xyz.max(axis=1)).max() > 1e-9:
            found.append("header bounds %s..%s, points %s..%s" % (h.mins, h.maxs, xyz.min(axis=1), xyz.max(axis=1)))
    want = np.vstack([expected["x"], expected["y"], expected["z"]])
    err = np.abs(xyz - want).max() if n else 0.0
    if err > 0.5e-4 + 1e-7:
        found.append("a coordinate %.3g m from the one written (0.05 mm allowed)" % err)
    intensity = np.clip(np.round(expected["intensity"] * 256.0), 0, 65535)
    if not np.array_equal(np.asarray(las.intensity), intensity.astype(np.uint16)):
        found.append("intensity is not the ridge strength times 256")
    if not np.array_equal(np.asarray(las.point_source_id), np.clip(expected["laser_id"], 0, 65535).astype(np.uint16)):
        found.append("point source id is not the laser id")
    if not np.array_equal(np.asarray(las.user_data), np.clip(np.round(expected["quality"] * 255.0), 0, 255).astype(np.uint8)):
        found.append("user data is not the quality times 255")
    for name, kind in (("ridge_strength", np.float32), ("quality", np.float32), ("laser_id", np.int32)):
        column = "intensity" if name == "ridge_strength" else name
        if name not in list(las.point_format.extra_dimension_names):
            found.append("no extra bytes attribute %s" % name)
        elif not np.array_equal(np.asarray(las[name]), expected[column].astype(kind)):
            found.append("extra bytes %s differ from the values written" % name)
    wall_clock = n > 0 and bool((expected["time"] >= 1e9).all())
    standard = h.global_encoding.gps_time_type == laspy.header.GpsTimeType.STANDARD
    if standard != wall_clock:
        found.append("GPS time type %s for %s times" % (h.global_encoding.gps_time_type, "wall-clock" if wall_clock else "scan"))
    time = expected["time"] - ADJUSTED if wall_clock else expected["time"]
    if n and np.abs(np.asarray(las.gps_time) - time).max() > 1e-6:
        found.append("GPS time %.9g s from the time written" % np.abs(np.asarray(las.gps_time) - time).max())
    return found


def main():
    las = laspy.read(sys.argv[1])
    data = np.loadtxt(sys.argv[2], delimiter=",", ndmin=2)
    if data.size == 0:
        data = np.zeros((0, 7))
    names = ["x", "y", "z", "intensity", "quality", "laser_id", "time"]
    expected = {k: data[:, i] for i, k in enumerate(names)}
    expected["laser_id"] = expected["laser_id"].astype(np.int64)
    found = problems(las, expected)
    if found:
        print("check_las: %s: %s" % (sys.argv[1], "; ".join(found)))
        return 1
    if len(expected["x"]) > 0:
        moved = {k: v.copy() for k, v in expected.items()}
        moved["x"][len(moved["x"]) // 2] += 2e-4
        if not problems(las, moved):
            print("check_las: a point moved by 0.2 mm still passed: the check cannot fail")
            return 1
    print("check_las: %s: %d points, header and every field as written (laspy %s)"
          % (sys.argv[1], len(expected["x"]), laspy.__version__))
    return 0


if __name__ == "__main__":
    sys.exit(main())
