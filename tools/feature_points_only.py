#!/usr/bin/env python3
"""How well the estimate does from the 42 feature points alone, scored on all 468 landmarks.

    python3 tools/feature_points_only.py TRACKS.csv OUT_DIR [--estimate target/release/estimate]

TRACKS.csv is a dense landmark track (frame,index,x,y with MediaPipe's 468 landmarks a frame,
e.g. assets/samples/real-smile-mediapipe-landmarks.csv). Its rows of the feature points'
vertices (assets/feature_points.toml) go to OUT_DIR/feature_points.csv, `estimate --tracks`
runs on those alone into OUT_DIR/estimate/, and its regenerated.csv is scored against all of
TRACKS.csv's landmarks: at the neutral frame (frame 0: how well the person's shape is spread
between the 42 points) and over every frame. OUT_DIR must not exist or be empty.
"""
import argparse
import csv
import math
import os
import subprocess
import sys
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def read(path):
    points = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            points[(int(row["frame"]), int(row["index"]))] = (float(row["x"]), float(row["y"]))
    return points


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("tracks")
    parser.add_argument("out")
    parser.add_argument("--estimate", default=os.path.join(ROOT, "target", "release", "estimate"))
    args = parser.parse_args()
    if os.path.exists(args.out) and os.listdir(args.out):
        sys.exit(f"{args.out}: not empty; give a new folder")
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(ROOT, "assets", "feature_points.toml"), "rb") as f:
        vertices = {p["vertex"] for p in tomllib.load(f)["point"]}
    sparse = os.path.join(args.out, "feature_points.csv")
    with open(args.tracks, newline="") as f, open(sparse, "w", newline="") as out:
        reader, writer = csv.reader(f), csv.writer(out)
        writer.writerow(next(reader))
        writer.writerows(row for row in reader if int(row[1]) in vertices)
    estimate_out = os.path.join(args.out, "estimate")
    subprocess.run([args.estimate, "--tracks", sparse, "--no-frames", "--out", estimate_out], check=True,
                   stdout=subprocess.DEVNULL)
    truth, regenerated = read(args.tracks), read(os.path.join(estimate_out, "regenerated.csv"))
    common = [k for k in regenerated if k in truth and k[1] < 468]
    neutral = [math.dist(truth[k], regenerated[k]) for k in common if k[0] == 0]
    every = [math.dist(truth[k], regenerated[k]) for k in common]
    frames = len({k[0] for k in common})
    print(f"{len(vertices)} feature points given; all 468 landmarks: neutral frame {sum(neutral) / len(neutral):.3f} px, "
          f"every frame {sum(every) / len(every):.3f} px ({frames} frames)")


if __name__ == "__main__":
    main()
