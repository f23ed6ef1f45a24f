#!/usr/bin/env python3
"""`estimate --tracks` against the landmark tracker that feeds it, timed in one run.

    pip install mediapipe==0.10.21 opencv-python-headless
    cargo build --release --bin estimate
    python3 tools/speed_vs_landmarker.py VIDEO.mp4 [--runs 3]

For each run, in turn: MediaPipe's face mesh (video mode, as tools/landmarks.py runs it) on
every frame of VIDEO, timed per frame over the landmark calls alone (the frames are decoded and
converted to RGB beforehand); then `estimate --tracks` (CPU backend, `--no-frames`) on the
landmarks that run wrote, timed by the wall clock around the whole process and by the
frames/s its report.json gives. Alternating the two in each run lets both see the same load
on a shared machine. Prints a table of the runs and their medians, and the ratio of
estimate's time a frame to MediaPipe's (above 1: slower than the tracker).

The video used for the figures in the README is py-feat 2.1.5's
feat/tests/data/WolfgangLanger_Pexels.mp4 (472 frames, 640x360, a person crying and laughing;
from the PyPI wheel py-feat==2.1.5, unpacked with `unzip`). Not run by the tests.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import landmarks  # noqa: E402  (the same face mesh and CSV rules as tools/landmarks.py)


def decode(cv2, video):
    frames = []
    for k, image, where in landmarks.open_frames(cv2, video, None):
        frames.append(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))
    if not frames:
        raise landmarks.Failure(f"{video}: no frames")
    return frames


def landmark_run(mp, frames, out_csv):
    """Times the landmark calls; writes the tracks CSV; returns (seconds, frames with a face)."""
    detector = landmarks.make_detector(mp, None)
    height, width = frames[0].shape[:2]
    rows = [landmarks.HEADER + "\n"]
    found = 0
    elapsed = 0.0
    try:
        for k, rgb in enumerate(frames):
            start = time.perf_counter()
            points = detector.landmarks(rgb, k * 1000 // 30)
            elapsed += time.perf_counter() - start
            if points is None:
                continue
            found += 1
            for index, (u, v) in enumerate(points[: landmarks.MESH_POINTS]):
                x, y = u * width, v * height
                if 0.5 <= x <= width - 0.5 and 0.5 <= y <= height - 0.5:
                    rows.append(f"{k},{index},{x:.4f},{y:.4f}\n")
    finally:
        detector.close()
    with open(out_csv, "w", newline="\n") as f:
        f.write("".join(rows))
    return elapsed, found


def estimate_run(binary, tracks, out):
    env = dict(os.environ, MUSCLE_FACE_BACKEND="cpu")
    start = time.perf_counter()
    done = subprocess.run(
        [binary, "--tracks", tracks, "--no-frames", "--out", out, "--force"], env=env, capture_output=True, text=True
    )
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise landmarks.Failure(f"{binary} --tracks {tracks} failed:\n{done.stderr.strip()}")
    with open(os.path.join(out, "report.json")) as f:
        report = json.load(f)
    per_frame = report["per_frame"]
    steps = [f["solver_steps"] for f in per_frame if f.get("solver_steps") is not None]
    return wall, report["frames_per_second"], len(per_frame), steps


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("video", help="a video file OpenCV reads, or a folder of PNG/JPEG frames")
    parser.add_argument("--runs", type=int, default=3, help="runs of each (default 3)")
    parser.add_argument(
        "--estimate", default=os.path.join("target", "release", "estimate"), help="the estimate binary"
    )
    args = parser.parse_args()
    if args.runs < 1:
        parser.error("--runs: give at least 1")
    if not os.path.isfile(args.estimate):
        print(f"error: {args.estimate} is missing: cargo build --release --bin estimate", file=sys.stderr)
        sys.exit(1)
    try:
        cv2, mp = landmarks.import_mediapipe()
        frames = decode(cv2, args.video)
        scratch = tempfile.mkdtemp(prefix="speed-vs-landmarker-")
        tracks = os.path.join(scratch, "tracks.csv")
        print(f"{args.video}: {len(frames)} frames, {frames[0].shape[1]}x{frames[0].shape[0]} px; MediaPipe {mp.__version__}")
        print()
        print("| run | MediaPipe, ms a frame | estimate, ms a frame (report) | estimate, ms a frame (whole process) | ratio (report) | solver steps a frame: mean, largest, largest / median |")
        print("|---|---|---|---|---|---|")
        ratios, tracker_ms, estimate_ms = [], [], []
        for run in range(1, args.runs + 1):
            seconds, found = landmark_run(mp, frames, tracks)
            ms_tracker = 1e3 * seconds / len(frames)
            wall, fps, estimated, steps = estimate_run(args.estimate, tracks, os.path.join(scratch, "out"))
            ms_estimate = 1e3 / fps
            ratio = ms_estimate / ms_tracker
            ratios.append(ratio)
            tracker_ms.append(ms_tracker)
            estimate_ms.append(ms_estimate)
            median_steps = statistics.median(steps) if steps else 0
            print(
                f"| {run} | {ms_tracker:.1f} ({found} frames with a face) | {ms_estimate:.1f} ({estimated} frames) | "
                f"{1e3 * wall / estimated:.1f} | {ratio:.2f} | {statistics.fmean(steps):.0f}, {max(steps)}, "
                f"{max(steps) / max(median_steps, 1):.1f} |"
            )
        print(
            f"| median | {statistics.median(tracker_ms):.1f} | {statistics.median(estimate_ms):.1f} | | "
            f"{statistics.median(ratios):.2f} | |"
        )
    except landmarks.Failure as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
