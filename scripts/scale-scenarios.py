#!/usr/bin/env python3
"""Writes scenarios/scale/team-N.toml for N = 4, 8, 16, 32, 64: a team and an object that grow
together (the object's perimeter about 0.17-0.44 m per robot, its mass with its area), so that
`scripts/cpu-per-sim-second.sh scenarios/scale/team-*.toml` shows how each part's cost grows with
the team (docs/performance.md, *Many robots*). Run from the repository's root:

    python3 scripts/scale-scenarios.py
"""

BOX = (0.28, 0.16)  # the paper's box footprint, m (scenario/src/boxes.rs)
# N: (columns, rows of boxes, lab width, lab height, half the path's length)
TEAMS = {
    4: (2, 2, 6.0, 5.0, 1.2),
    8: (3, 3, 6.0, 5.0, 1.2),
    16: (4, 4, 6.0, 5.0, 1.2),
    32: (8, 6, 10.0, 8.0, 1.5),
    64: (12, 12, 14.0, 10.0, 2.0),
}


def scenario(n, cols, rows, width, height, extent):
    boxes = []
    for i in range(cols):
        for j in range(rows):
            x = (i - (cols - 1) / 2) * BOX[0]
            y = (j - (rows - 1) / 2) * BOX[1]
            boxes.append(f"{{ x = {x:.3f}, y = {y:.3f}, rotated = false }}")
    size = (cols * BOX[0], rows * BOX[1])
    mass = 0.12 * cols * rows
    # Half the team on each long wall, facing the object, evenly spaced.
    per_wall = [n - n // 2, n // 2]
    starts = []
    for wall, count in enumerate(per_wall):
        y = (-1 if wall == 0 else 1) * (height / 2 - 0.3)
        heading = 1.5708 if wall == 0 else -1.5708
        span = width - 1.0
        for k in range(count):
            x = -span / 2 + span * (k + 0.5) / count
            starts.append(f"  [{x:.2f}, {y:.2f}, {heading}],")
    # A straight push across the lab: off the straight (an S, a diagonal) the objects of 32 and
    # 64 robots crawl, their identified friction below the true one (docs/performance.md,
    # *Many robots*).
    path = [(-extent, 0.0, 0.0), (extent, 0.0, 0.0)]
    waypoints = "\n".join(f"  [{x:.4f}, {y:.4f}, {t:.4f}]," for x, y, t in path)
    return f"""# Scale: {n} robots on an object that grows with the team ({cols} x {rows} boxes,
# {size[0] * 1000:.0f} x {size[1] * 1000:.0f} mm, {mass:.2f} kg) in a {width:g} m x {height:g} m lab,
# robots starting on both long walls; a straight push across the lab.
# Written by scripts/scale-scenarios.py (edit it, not this file). The robots are smaller than the
# paper's (r = 6 cm, d_min = 0.14 m) so that the team fits around the object.
name = "team-{n}"
description = "{n} robots (r = 6 cm), {cols} x {rows} boxes ({size[0] * 1000:.0f} x {size[1] * 1000:.0f} mm, {mass:.2f} kg), {width:g} x {height:g} m lab, straight push of {2 * extent:g} m"
time_limit = 900.0

[lab]
min = [{-width / 2}, {-height / 2}]
max = [{width / 2}, {height / 2}]

[object]
shape = {{ boxes = [{", ".join(boxes)}] }}
friction = 0.3

[robots]
count = {n}
radius = 0.06
sensor_length = 0.02
min_distance = 0.14
corner_margin = 0.02
body_clearance = 0.01
start = [
{chr(10).join(starts)}
]

[path]
waypoints = [
{waypoints}
]

[robot.modes]
# Standing teammates are kept this far apart (centre distance): two radii and the body
# clearance, below min_distance (the default 0.29 m is for the paper's r = 13.5 cm robots).
obstacle_clearance = 0.13
"""


LOSSY = """
# A lossy network (as scenarios/network/rect-square-loss30.toml): how long the negotiation of
# the first formation takes when three messages in ten are lost.
[network]
latency = 0.01
jitter = 0.02
loss = 0.30
duplication = 0.05
reorder = 0.10
"""


if __name__ == "__main__":
    for n, (cols, rows, width, height, extent) in TEAMS.items():
        with open(f"scenarios/scale/team-{n}.toml", "w") as f:
            f.write(scenario(n, cols, rows, width, height, extent))
    text = scenario(64, *TEAMS[64]).replace('name = "team-64"', 'name = "team-64-loss30"')
    with open("scenarios/scale/team-64-loss30.toml", "w") as f:
        f.write(text + LOSSY)
