#!/usr/bin/env python3
"""Writes amphora.ply: a closed, revolved amphora-like vase in millimetres, base at z = 0.

The profile runs from the axis at the foot, up the outside to the lip, and down the inside of the
mouth back to the axis, so the surface is watertight; faces wind counter-clockwise seen from
outside. Run from this folder: python3 make_amphora.py
"""
import math

SEGMENTS = 24  # around the axis
# (radius, height) in mm, from the foot's centre round to the bottom of the mouth.
PROFILE = [
    (0, 0), (42, 0), (48, 10), (75, 55), (102, 130), (108, 175), (95, 235), (62, 285),
    (40, 320), (38, 360), (50, 392), (50, 400), (41, 400), (33, 370), (0, 355),
]


def main():
    vertices = []
    rings = []  # per profile point: the vertex indices around the axis (one for the axis)
    for r, z in PROFILE:
        if r == 0:
            rings.append([len(vertices)] * SEGMENTS)
            vertices.append((0.0, 0.0, float(z)))
            continue
        ring = []
        for k in range(SEGMENTS):
            a = 2 * math.pi * k / SEGMENTS
            ring.append(len(vertices))
            vertices.append((r * math.cos(a), r * math.sin(a), float(z)))
        rings.append(ring)

    faces = []
    for lower, upper in zip(rings, rings[1:]):
        for k in range(SEGMENTS):
            k1 = (k + 1) % SEGMENTS
            a, b, c, d = lower[k], lower[k1], upper[k1], upper[k]
            for tri in ((a, b, c), (a, c, d)):
                if len(set(tri)) == 3:
                    faces.append(tri)

    # Outward winding gives a positive signed volume for a closed surface.
    volume = 0.0
    for i, j, k in faces:
        (ax, ay, az), (bx, by, bz), (cx, cy, cz) = vertices[i], vertices[j], vertices[k]
        volume += (ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx))
    if volume < 0:
        faces = [(i, k, j) for i, j, k in faces]

    with open("amphora.ply", "w") as out:
        out.write("ply\nformat ascii 1.0\n")
        out.write("comment amphora-like vase, millimetres, base centre at the origin, z up\n")
        out.write("comment written by make_amphora.py in this folder\n")
        out.write("element vertex %d\nproperty float x\nproperty float y\nproperty float z\n"
                  % len(vertices))
        out.write("element face %d\nproperty list uchar int vertex_indices\nend_header\n"
                  % len(faces))
        for v in vertices:
            out.write("%.3f %.3f %.3f\n" % v)
        for f in faces:
            out.write("3 %d %d %d\n" % f)
    print("%d vertices, %d triangles, volume %.2f l" % (len(vertices), len(faces),
                                                         abs(volume) / 6e6))


if __name__ == "__main__":
    main()
