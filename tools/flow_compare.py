#!/usr/bin/env python3
"""OpenCV's dense optical flow against the truth, beside the project's Lucas-Kanade tracker.

    pip install numpy opencv-python-headless
    cargo run --release --bin out_of_model -- --write-textured DIR
    python3 tools/flow_compare.py DIR
    python3 tools/flow_compare.py DIR --ours 'out/flow-{expression}'

DIR is what `out_of_model --write-textured DIR` writes: per expression (anger, disgust, fear,
happiness, sadness, surprise) DIR/EXPRESSION/frames/frame_NNNN.png, frame 0 neutral, with
DIR/EXPRESSION/truth_tracks.csv (every vertex in every frame) and DIR/EXPRESSION/neutral.csv
(frame 0 alone), tracks CSVs: frame,index,x,y in px, origin top-left, y down, the centre of
pixel (i, j) at (i + 0.5, j + 0.5). Every subfolder holding the three is used, in name order.

Each OpenCV method follows the neutral points (neutral.csv) through the frames, on grey frames
(0.299 R + 0.587 G + 0.114 B, 8 bits, as cv2.cvtColor makes them):
  * anchored: every frame registered to the neutral frame, as the project's tracker does:
    the dense flow from frame 0 to frame k, sampled bilinearly at each neutral point;
  * chained (unless --no-chained): the flow from frame k-1 to frame k, sampled at each
    point's position in frame k-1, accumulated.
A point is left out of a frame, as the project does, when its forward-backward check fails:
anchored, the flow from frame k back to frame 0, sampled at the moved point, does not bring
it back within 1.0 px (--max-round-trip) of where it started; chained, the same check on each
step from frame k-1 to k, and a point that fails one step stays out of every later frame.
A point that leaves the span of the pixel centres is left out too.

Methods (--methods picks some):
  * farneback: cv2.calcOpticalFlowFarneback, pyr_scale 0.5, levels 4, winsize 15,
    iterations 3, poly_n 5, poly_sigma 1.1, flags 0;
  * dis-ultrafast, dis-fast, dis-medium: cv2.DISOpticalFlow_create at those presets.

With --ours PATTERN (its {expression} replaced by each expression's name, e.g.
out/flow-{expression}, each the --out folder of
`estimate DIR/EXPRESSION/frames --flow --tracks DIR/EXPRESSION/neutral.csv`), the points in
each folder's tracked.csv (a neutral point absent from a frame, or with empty x, y, was left
out) are scored the same way, in the same table.

Per method and variant: the mean end-point error (px) of the points it kept against the
truth, pooled over the point-frames of frames 1.. of every expression, their 95th percentile,
the points left out (% of the point-frames whose truth is known), and the speed: flow
computations per second, timing the calcOpticalFlow calls alone (forward and backward, after
one untimed call per method), with cv2.setNumThreads(2) (--threads). Prints a Markdown table
(with --per-expression, one more of each expression's mean error; with --ours, one more of
each method's and the project's mean errors on the point-frames both kept, so that accuracy
is compared on the same points), and the truth's mean motion from frame 0 for scale. Exits non-zero, naming the file and what is wrong, on any
error.
"""
import argparse
import csv
import math
import os
import re
import sys
import time

HEADER = ["frame", "index", "x", "y"]
FARNEBACK = dict(pyr_scale=0.5, levels=4, winsize=15, iterations=3, poly_n=5, poly_sigma=1.1, flags=0)
DIS_PRESETS = {"dis-ultrafast": "ULTRAFAST", "dis-fast": "FAST", "dis-medium": "MEDIUM"}
METHODS = ["farneback", *DIS_PRESETS]


class Failure(Exception):
    """An error to print (it names the file and what is wrong) before exiting with status 1."""


def natural_key(name):
    """Digit runs compare as numbers, so frame_2 comes before frame_10."""
    return [(0, int(part), part) if part.isdigit() else (1, 0, part) for part in re.split(r"(\d+)", name) if part]


def read_tracks(path):
    """{frame: {index: (x, y)}} of a tracks CSV; a row with empty x and y is a missing point."""
    frames = {}
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                raise Failure(f"{path}: the file is empty")
            if [h.strip() for h in header] != HEADER:
                raise Failure(f"{path}:1: expected the header {','.join(HEADER)}, found {','.join(header)}")
            for row in reader:
                line = reader.line_num
                if not row or all(not field.strip() for field in row):
                    continue
                if len(row) != 4:
                    raise Failure(f"{path}:{line}: expected 4 fields (frame,index,x,y), found {len(row)}")
                frame, index, x, y = (field.strip() for field in row)
                try:
                    frame, index = int(frame), int(index)
                except ValueError:
                    raise Failure(f"{path}:{line}: frame and index must be integers, found {frame!r}, {index!r}") from None
                if frame < 0 or index < 0:
                    raise Failure(f"{path}:{line}: frame and index must not be negative")
                if not x and not y:
                    continue
                try:
                    point = (float(x), float(y))
                except ValueError:
                    raise Failure(f"{path}:{line}: x and y must be numbers (or both empty), found {x!r}, {y!r}") from None
                if not all(math.isfinite(c) for c in point):
                    raise Failure(f"{path}:{line}: point ({x}, {y}) is not finite")
                frames.setdefault(frame, {})[index] = point
    except OSError as e:
        raise Failure(f"{path}: cannot read ({e.strerror})") from None
    except UnicodeDecodeError:
        raise Failure(f"{path}: not a text file") from None
    except csv.Error as e:
        raise Failure(f"{path}: not a CSV file ({e})") from None
    return frames


class Expression:
    """One expression's grey frames, truth and neutral points."""

    def __init__(self, cv2, np, folder):
        self.name = os.path.basename(os.path.normpath(folder))
        frames_dir = os.path.join(folder, "frames")
        if not os.path.isdir(frames_dir):
            raise Failure(f"{frames_dir}: not a folder of frames")
        names = sorted((n for n in os.listdir(frames_dir) if n.lower().endswith(".png")), key=natural_key)
        if len(names) < 2:
            raise Failure(f"{frames_dir}: needs the neutral frame and at least one more PNG, found {len(names)}")
        self.grey = []
        for k, name in enumerate(names):
            path = os.path.join(frames_dir, name)
            image = cv2.imread(path, cv2.IMREAD_COLOR)
            if image is None:
                raise Failure(f"frame {k} ({path}): not a PNG image OpenCV can read")
            if self.grey and image.shape[:2] != self.grey[0].shape:
                h, w = self.grey[0].shape
                raise Failure(f"frame {k} ({path}): {image.shape[1]}x{image.shape[0]} px, but frame 0 is {w}x{h} px")
            self.grey.append(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))
        self.height, self.width = self.grey[0].shape
        truth_path = os.path.join(folder, "truth_tracks.csv")
        self.truth = read_tracks(truth_path)
        neutral_path = os.path.join(folder, "neutral.csv")
        neutral = read_tracks(neutral_path).get(0)
        if not neutral:
            raise Failure(f"{neutral_path}: no point in frame 0")
        self.indices = sorted(neutral)
        # Array coordinates: pixel centres at whole numbers.
        self.neutral = np.array([neutral[v] for v in self.indices], dtype=np.float64) - 0.5
        self.scored = [k for k in range(1, len(self.grey)) if self.truth.get(k)]
        if not self.scored:
            raise Failure(f"{truth_path}: no truth for any of frames 1..{len(self.grey) - 1}")
        # Per scored frame: which neutral points have a truth, and where (array coordinates).
        self.truth_mask, self.truth_at = {}, {}
        for k in self.scored:
            seen = self.truth[k]
            self.truth_mask[k] = np.array([v in seen for v in self.indices])
            self.truth_at[k] = np.array([seen.get(v, (np.nan, np.nan)) for v in self.indices]) - 0.5


def expressions_in(cv2, np, folder):
    if not os.path.isdir(folder):
        raise Failure(f"{folder}: no such folder (give the folder written by out_of_model --write-textured)")
    wanted = ("frames", "truth_tracks.csv", "neutral.csv")
    found = [
        os.path.join(folder, n)
        for n in sorted(os.listdir(folder))
        if all(os.path.exists(os.path.join(folder, n, w)) for w in wanted)
    ]
    if not found:
        raise Failure(f"{folder}: no subfolder holds frames/, truth_tracks.csv and neutral.csv")
    return [Expression(cv2, np, f) for f in found]


class Flow:
    """A dense flow method; times its calls."""

    def __init__(self, cv2, name):
        self.name, self.cv2 = name, cv2
        self.seconds, self.calls = 0.0, 0
        if name == "farneback":
            self.label = "Farneback"
            self.compute = lambda a, b: cv2.calcOpticalFlowFarneback(a, b, None, **FARNEBACK)
        else:
            preset = DIS_PRESETS[name]
            value = getattr(cv2, f"DISOPTICAL_FLOW_PRESET_{preset}", None)
            if value is None:
                value = getattr(cv2, f"DISOpticalFlow_PRESET_{preset}")
            dis = cv2.DISOpticalFlow_create(value)
            self.label = f"DIS {preset}"
            self.compute = lambda a, b: dis.calc(a, b, None)

    def warm_up(self, grey):
        self.compute(grey, grey)

    def __call__(self, a, b):
        start = time.perf_counter()
        flow = self.compute(a, b)
        self.seconds += time.perf_counter() - start
        self.calls += 1
        return flow


def sample(np, flow, points):
    """The flow (H x W x 2) bilinearly interpolated at points (N x 2, array coordinates, clamped
    to the image)."""
    h, w = flow.shape[:2]
    x = np.clip(points[:, 0], 0.0, w - 1.0)
    y = np.clip(points[:, 1], 0.0, h - 1.0)
    x0 = np.minimum(np.floor(x).astype(np.int64), w - 2)
    y0 = np.minimum(np.floor(y).astype(np.int64), h - 2)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    top = flow[y0, x0] * (1 - fx) + flow[y0, x0 + 1] * fx
    bottom = flow[y0 + 1, x0] * (1 - fx) + flow[y0 + 1, x0 + 1] * fx
    return top * (1 - fy) + bottom * fy


def inside(np, points, width, height):
    x, y = points[:, 0], points[:, 1]
    return np.isfinite(x) & np.isfinite(y) & (x >= 0) & (y >= 0) & (x <= width - 1) & (y <= height - 1)


def step(np, flow, a, b, start, limit, width, height):
    """Points start in frame a moved into frame b by the flow, and whether each passed the
    forward-backward check (and stayed in the image)."""
    moved = start + sample(np, flow(a, b), start)
    back = moved + sample(np, flow(b, a), moved)
    ok = inside(np, moved, width, height) & (np.linalg.norm(back - start, axis=1) <= limit)
    return moved, ok


def anchored(np, flow, e, limit):
    """{frame: (positions, kept)} with every frame registered to the neutral frame."""
    result = {}
    start_ok = inside(np, e.neutral, e.width, e.height)
    for k in e.scored:
        moved, ok = step(np, flow, e.grey[0], e.grey[k], e.neutral, limit, e.width, e.height)
        result[k] = (moved, ok & start_ok)
    return result


def chained(np, flow, e, limit):
    """{frame: (positions, kept)} with frame-to-frame flow accumulated; out once, out after."""
    result = {}
    position = e.neutral.copy()
    alive = inside(np, position, e.width, e.height)
    for k in range(1, e.scored[-1] + 1):
        moved, ok = step(np, flow, e.grey[k - 1], e.grey[k], position, limit, e.width, e.height)
        alive &= ok
        position = moved
        if k in e.truth_mask:
            result[k] = (position.copy(), alive.copy())
    return result


def ours(np, e, pattern):
    """{frame: (positions, kept)} from the project's tracked.csv for this expression."""
    folder = pattern.replace("{expression}", e.name)
    path = os.path.join(folder, "tracked.csv")
    if not os.path.isfile(path):
        raise Failure(f"{path}: no such file (--ours {pattern} for {e.name}: give estimate's --out folders)")
    tracked = read_tracks(path)
    result = {}
    for k in e.scored:
        seen = tracked.get(k, {})
        kept = np.array([v in seen for v in e.indices])
        positions = np.array([seen.get(v, (np.nan, np.nan)) for v in e.indices], dtype=np.float64) - 0.5
        result[k] = (positions, kept)
    return result


class Score:
    def __init__(self):
        self.errors, self.left_out, self.known = [], 0, 0
        self.by_expression = {}
        # Per point-frame whose truth is known, in one order for every method: its error, or
        # NaN where the method left it out (to compare methods on the points both kept).
        self.aligned = []

    def add(self, np, e, tracked):
        errors = []
        for k in e.scored:
            positions, kept = tracked[k]
            known = e.truth_mask[k]
            self.known += int(known.sum())
            self.left_out += int((known & ~kept).sum())
            both = known & kept
            errors.append(np.linalg.norm(positions[both] - e.truth_at[k][both], axis=1))
            aligned = np.full(len(known), np.nan)
            aligned[both] = errors[-1]
            self.aligned.append(aligned[known])
        errors = np.concatenate(errors)
        self.errors.append(errors)
        self.by_expression[e.name] = float(errors.mean()) if errors.size else math.nan

    def on_both(self, np, other):
        """(this method's mean error, the other's, the share of point-frames) on the
        point-frames that both kept."""
        mine, theirs = np.concatenate(self.aligned), np.concatenate(other.aligned)
        both = ~np.isnan(mine) & ~np.isnan(theirs)
        if not both.any():
            return math.nan, math.nan, 0.0
        return float(mine[both].mean()), float(theirs[both].mean()), 100.0 * both.sum() / both.size

    def summary(self, np):
        errors = np.concatenate(self.errors) if self.errors else np.zeros(0)
        mean = float(errors.mean()) if errors.size else math.nan
        p95 = float(np.percentile(errors, 95)) if errors.size else math.nan
        return mean, p95, 100.0 * self.left_out / max(self.known, 1)


def number(value, digits):
    return "—" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("dir", help="folder written by out_of_model --write-textured")
    parser.add_argument("--ours", metavar="PATTERN", help="estimate --out folders, {expression} for the expression")
    parser.add_argument("--methods", default=",".join(METHODS), help=f"comma-separated, of {','.join(METHODS)}")
    parser.add_argument("--no-chained", action="store_true", help="skip the chained variant")
    parser.add_argument("--max-round-trip", type=float, default=1.0, metavar="PX", help="forward-backward limit (1.0)")
    parser.add_argument("--threads", type=int, default=2, help="cv2.setNumThreads (2)")
    parser.add_argument("--per-expression", action="store_true", help="also a table of each expression's mean error")
    args = parser.parse_args()
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        parser.error(f"--methods {args.methods}: choose from {','.join(METHODS)}")
    if args.ours is not None and "{expression}" not in args.ours:
        parser.error(f"--ours {args.ours}: the pattern needs {{expression}} where the expression's name goes")
    if not args.max_round_trip > 0:
        parser.error("--max-round-trip must be positive")
    if args.threads < 1:
        parser.error("--threads must be at least 1")
    try:
        run(args, methods)
    except Failure as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)


def run(args, methods):
    try:
        import cv2
        import numpy as np
    except ImportError as e:
        raise Failure(f"{e.name} is not installed: pip install numpy opencv-python-headless") from None
    cv2.setNumThreads(args.threads)
    expressions = expressions_in(cv2, np, args.dir)
    ours_score = None
    if args.ours is not None:  # read first: a wrong pattern fails before the flow runs
        ours_score = Score()
        for e in expressions:
            ours_score.add(np, e, ours(np, e, args.ours))
    rows = []
    for name in methods:
        flow = Flow(cv2, name)
        flow.warm_up(expressions[0].grey[0])
        variants = [("anchored", anchored)] + ([] if args.no_chained else [("chained", chained)])
        for variant, track in variants:
            score = Score()
            flow.seconds, flow.calls = 0.0, 0
            for e in expressions:
                score.add(np, e, track(np, flow, e, args.max_round_trip))
            rows.append((flow.label, variant, score, flow.calls / flow.seconds if flow.seconds > 0 else None))
    if ours_score is not None:
        rows.append(("ours (Lucas-Kanade)", "anchored", ours_score, None))

    e0 = expressions[0]
    frames = sorted({k for e in expressions for k in e.scored})
    print(
        f"{len(expressions)} expressions ({', '.join(e.name for e in expressions)}), frames "
        f"{frames[0]}..{frames[-1]}, {e0.width}x{e0.height} px, {len(e0.indices)} neutral points; "
        f"OpenCV {cv2.__version__}, cv2.setNumThreads({args.threads}); forward-backward limit "
        f"{args.max_round_trip} px"
    )
    if "farneback" in methods:
        print(
            "Farneback: pyr_scale {pyr_scale}, levels {levels}, winsize {winsize}, iterations {iterations}, "
            "poly_n {poly_n}, poly_sigma {poly_sigma}, flags {flags}".format(**FARNEBACK)
        )
    print()
    print("| method | variant | mean error (px) | 95th percentile (px) | left out (%) | flow/s |")
    print("| --- | --- | ---: | ---: | ---: | ---: |")
    for label, variant, score, speed in rows:
        mean, p95, left_out = score.summary(np)
        print(f"| {label} | {variant} | {number(mean, 3)} | {number(p95, 3)} | {number(left_out, 1)} | {number(speed, 1)} |")
    if ours_score is not None:
        print()
        print("On the point-frames that both the project's tracker and each method kept:")
        print()
        print("| method | variant | kept by both (%) | its mean error (px) | the project's mean error (px) |")
        print("| --- | --- | ---: | ---: | ---: |")
        for label, variant, score, _ in rows[:-1]:
            theirs, mine, share = score.on_both(np, ours_score)
            print(f"| {label} | {variant} | {number(share, 1)} | {number(theirs, 3)} | {number(mine, 3)} |")
    if args.per_expression:
        print()
        print("Mean error (px) by expression:")
        print()
        print("| method | variant | " + " | ".join(e.name for e in expressions) + " |")
        print("| --- | --- |" + " ---: |" * len(expressions))
        for label, variant, score, _ in rows:
            cells = " | ".join(number(score.by_expression[e.name], 3) for e in expressions)
            print(f"| {label} | {variant} | {cells} |")
    print()
    print("Truth's mean motion from frame 0 (px), for scale:")
    print()
    print("| expression | mean over frames | last frame |")
    print("| --- | ---: | ---: |")
    all_motion = []
    for e in expressions:
        by_frame = []
        for k in e.scored:
            seen = e.truth[k]
            start = e.truth.get(0, {})
            common = [v for v in seen if v in start]
            distances = [math.dist(seen[v], start[v]) for v in common]
            if distances:
                by_frame.append(sum(distances) / len(distances))
        all_motion += by_frame
        mean = sum(by_frame) / len(by_frame) if by_frame else math.nan
        print(f"| {e.name} | {number(mean, 3)} | {number(by_frame[-1] if by_frame else math.nan, 3)} |")
    if all_motion:
        print(f"| all | {sum(all_motion) / len(all_motion):.3f} | |")


if __name__ == "__main__":
    main()
