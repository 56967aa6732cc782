#!/usr/bin/env python3
"""Writes sim_fixture.yaml: the simulator's rotation-axis fixture.

An octagonal ring of eight walls round the scanner, each wall 1.25 m from the joint axis, facing
it, with four 90 mm tag36h11 tags 0.28 m apart, alternately 0.25 m and 0.45 m below the camera's
height (so that the tags of a wall are not on one line). The camera, tilted 15 degrees down with
about +-11.5 degrees of vertical and +-18 degrees of horizontal view in water, sees z from about
-0.08 to -0.65 m at 1.25 m, and two to four whole tags at every joint angle.
The fixture frame is scanner_base; corners counter-clockwise from the tag's bottom-left seen from
the front (from the axis), as libapriltag returns them.
  python3 make_sim_fixture.py > sim_fixture.yaml
"""
import math

APOTHEM_M = 1.25
TAG_M = 0.09
TAGS = [(-0.42, -0.25), (-0.14, -0.45), (0.14, -0.25), (0.42, -0.45)]  # (along, height) of centres

print(__doc__.split("\n\n")[0].replace("Writes sim_fixture.yaml: t", "# T"))
print("# Made by make_sim_fixture.py: an octagonal ring of walls 1.25 m from the joint axis, four")
print("# 90 mm tags on each (32 tags, ids 0-31), in scanner_base, metres.")
print("target_type: 'apriltag_fixture'")
print("tagFamily: 'tag36h11'")
print("tags:")
tag_id = 0
for wall in range(8):
    phi = 2.0 * math.pi * wall / 8
    inward = (-math.cos(phi), -math.sin(phi), 0.0)
    x = (math.sin(phi), -math.cos(phi), 0.0)  # right, seen from the axis: up x inward
    y = (0.0, 0.0, 1.0)
    for along, height in TAGS:
        centre = [APOTHEM_M * math.cos(phi) + along * x[0], APOTHEM_M * math.sin(phi) + along * x[1],
                  height]
        h = 0.5 * TAG_M
        corners = []
        for sx, sy in [(-1, -1), (1, -1), (1, 1), (-1, 1)]:
            corners.append([round(centre[k] + sx * h * x[k] + sy * h * y[k], 6) + 0.0
                            for k in range(3)])
        text = ", ".join("[" + ", ".join(f"{v:.6f}" for v in c) + "]" for c in corners)
        print(f"  - {{id: {tag_id}, corners: [{text}]}}")
        tag_id += 1
