#!/usr/bin/env python3
"""Mean distance (px) between two tracks CSVs (frame,index,x,y) over the points both give.

    python3 tools/score_tracks.py INPUT_TRACKS.csv OUT_DIR/regenerated.csv

Prints the mean over frames of each frame's mean distance, over every point in common, and
the same at the points of a vertex list given with --vertices 1,2,3.
"""
import argparse
import csv
import math
from collections import defaultdict


def read(path):
    frames = defaultdict(dict)
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            frames[int(row["frame"])][int(row["index"])] = (float(row["x"]), float(row["y"]))
    return frames


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("truth")
    parser.add_argument("regenerated")
    parser.add_argument("--vertices", help="comma-separated vertices to score alone")
    args = parser.parse_args()
    truth, regenerated = read(args.truth), read(args.regenerated)
    keep = set(int(v) for v in args.vertices.split(",")) if args.vertices else None
    means = []
    for frame, points in sorted(regenerated.items()):
        seen = truth.get(frame, {})
        common = [v for v in points if v in seen and (keep is None or v in keep)]
        if common:
            means.append(sum(math.dist(points[v], seen[v]) for v in common) / len(common))
    if not means:
        raise SystemExit("no frame and point in common")
    print(f"{len(means)} frames, mean {sum(means) / len(means):.3f} px")


if __name__ == "__main__":
    main()
