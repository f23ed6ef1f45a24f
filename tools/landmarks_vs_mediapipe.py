#!/usr/bin/env python3
"""The project's face landmarks (crates/landmarks) against MediaPipe's own, on the same frames.

    pip install mediapipe==0.10.21 opencv-python-headless
    python3 tools/landmarks_vs_mediapipe.py fixture VIDEO OUT_DIR [--frames 0-5] [--crop X,Y,W,H]
    python3 tools/landmarks_vs_mediapipe.py compare FRAMES_DIR OURS_STATIC.csv OURS_TRACKED.csv
    python3 tools/landmarks_vs_mediapipe.py compare FRAMES_DIR --run target/release/examples/landmarks_of_frames

`fixture` writes the chosen frames of VIDEO (cropped, if asked) as OUT_DIR/frame_NNNN.png and,
for exactly those pixels, MediaPipe's legacy face mesh (the same two .tflite models the project
ships) in static mode (`static.csv`: the detector on every frame) and in video mode
(`tracked.csv`: detected once, then followed), as tracks CSV (frame,index,x,y; px, the centre
of pixel (i, j) at (i + 0.5, j + 0.5)).

`compare` runs the same on a folder of frames and prints the mean distance (px) of the
project's landmarks (`landmarks` example or `estimate --landmarks-only` output) from
MediaPipe's, static against static and tracked against video mode, beside MediaPipe's own two
modes' distance, and MediaPipe's time a frame in each mode (its landmark calls alone). With
--run it first runs the project's `landmarks_of_frames` example on the frames (into a temporary
folder), so both sides' times come from one run, and prints their ratio.
Not run by the tests; the fixture it writes is what they check.
"""
import argparse
import csv
import os
import shutil
import sys
import time

MESH_POINTS = 468


def mediapipe_landmarks(images, static):
    import mediapipe as mp

    rows, times = {}, []
    with mp.solutions.face_mesh.FaceMesh(
        static_image_mode=static, max_num_faces=1, refine_landmarks=False, min_detection_confidence=0.5
    ) as mesh:
        for k, rgb in enumerate(images):
            started = time.perf_counter()
            result = mesh.process(rgb)
            times.append(time.perf_counter() - started)
            if not result.multi_face_landmarks:
                continue
            h, w = rgb.shape[:2]
            points = result.multi_face_landmarks[0].landmark[:MESH_POINTS]
            rows[k] = [(p.x * w, p.y * h) for p in points]
    return rows, times


def write_tracks(path, rows):
    with open(path + ".tmp", "w", newline="") as f:
        f.write("frame,index,x,y\n")
        for k in sorted(rows):
            for i, (x, y) in enumerate(rows[k]):
                f.write(f"{k},{i},{x:.4f},{y:.4f}\n")
    os.replace(path + ".tmp", path)


def read_tracks(path):
    rows = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            rows.setdefault(int(r["frame"]), {})[int(r["index"])] = (float(r["x"]), float(r["y"]))
    return rows


def frame_range(text):
    first, _, last = text.partition("-")
    return list(range(int(first), int(last or first) + 1))


def fixture(args):
    import cv2

    wanted = frame_range(args.frames)
    capture = cv2.VideoCapture(args.video)
    if not capture.isOpened():
        sys.exit(f"{args.video}: not a video OpenCV can read")
    images, k = [], 0
    while len(images) < len(wanted):
        ok, bgr = capture.read()
        if not ok:
            sys.exit(f"{args.video}: ends at frame {k}, before frame {wanted[len(images)]}")
        if k in wanted:
            if args.crop:
                x, y, w, h = (int(v) for v in args.crop.split(","))
                bgr = bgr[y : y + h, x : x + w]
            images.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
        k += 1
    os.makedirs(args.out, exist_ok=True)
    for n, rgb in enumerate(images):
        cv2.imwrite(os.path.join(args.out, f"frame_{n:04d}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    for name, static in (("static.csv", True), ("tracked.csv", False)):
        rows, _ = mediapipe_landmarks(images, static)
        write_tracks(os.path.join(args.out, name), rows)
    print(f"wrote {len(images)} frames of {args.video} (frames {args.frames}) and MediaPipe's landmarks to {args.out}")


def mean_distance(a, b):
    total, count = 0.0, 0
    for k in sorted(set(a) & set(b)):
        for i, p in a[k].items():
            if i in b[k]:
                q = b[k][i]
                total += ((p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2) ** 0.5
                count += 1
    return total / max(count, 1), len(set(a) & set(b))


def compare(args):
    import cv2

    names = sorted(n for n in os.listdir(args.frames) if n.lower().endswith((".png", ".jpg", ".jpeg")))
    images = [cv2.cvtColor(cv2.imread(os.path.join(args.frames, n)), cv2.COLOR_BGR2RGB) for n in names]
    static, static_times = mediapipe_landmarks(images, True)
    video, video_times = mediapipe_landmarks(images, False)
    as_dicts = lambda rows: {k: dict(enumerate(v)) for k, v in rows.items()}
    static, video = as_dicts(static), as_dicts(video)
    ours_ms = {}
    if args.run:
        import re
        import subprocess
        import tempfile

        out = tempfile.mkdtemp(prefix="landmarks-")
        printed = subprocess.run([args.run, args.frames, out], check=True, capture_output=True, text=True).stdout
        for line in printed.splitlines():
            m = re.match(r"(static|tracked)\.csv: .*?([0-9.]+) ms a frame \(median\)", line)
            if m:
                ours_ms[m.group(1)] = float(m.group(2))
        args.ours_static, args.ours_tracked = os.path.join(out, "static.csv"), os.path.join(out, "tracked.csv")
    if not (args.ours_static and args.ours_tracked):
        sys.exit("give OURS_STATIC.csv and OURS_TRACKED.csv, or --run")
    ours_static, ours_tracked = read_tracks(args.ours_static), read_tracks(args.ours_tracked)
    if args.run:
        shutil.rmtree(out)
    print(f"{len(images)} frames of {args.frames}")
    print("| pair | mean px | frames in common |")
    print("|---|---|---|")
    for label, a, b in (
        ("ours static vs MediaPipe static", ours_static, static),
        ("ours tracked vs MediaPipe video mode", ours_tracked, video),
        ("MediaPipe static vs MediaPipe video mode", static, video),
    ):
        d, n = mean_distance(a, b)
        print(f"| {label} | {d:.3f} | {n} |")
    ms = lambda t: 1000 * sorted(t)[len(t) // 2]
    print(f"MediaPipe a frame (median): static {ms(static_times):.2f} ms, video mode {ms(video_times):.2f} ms")
    if ours_ms:
        print(
            f"ours a frame (median): detector on every frame {ours_ms['static']:.2f} ms "
            f"({ours_ms['static'] / ms(static_times):.2f}x MediaPipe's static mode), tracked {ours_ms['tracked']:.2f} ms "
            f"({ours_ms['tracked'] / ms(video_times):.2f}x its video mode)"
        )


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    f = sub.add_parser("fixture")
    f.add_argument("video")
    f.add_argument("out")
    f.add_argument("--frames", default="0-5")
    f.add_argument("--crop")
    c = sub.add_parser("compare")
    c.add_argument("frames")
    c.add_argument("ours_static", nargs="?")
    c.add_argument("ours_tracked", nargs="?")
    c.add_argument("--run", metavar="LANDMARKS_OF_FRAMES")
    args = parser.parse_args()
    fixture(args) if args.command == "fixture" else compare(args)


if __name__ == "__main__":
    main()
