#!/usr/bin/env python3
"""The tracks CSV (frame,index,x,y) of a video or a folder of frames, from MediaPipe's face mesh.

    pip install mediapipe opencv-python-headless
    python3 tools/landmarks.py VIDEO.mp4 --out tracks.csv
    python3 tools/landmarks.py FRAMES_DIR --out neutral.csv --neutral-only
    python3 tools/landmarks.py VIDEO.mp4 --out tracks.csv --model face_landmarker.task

The input is a video file that OpenCV reads, one PNG/JPEG image, or a folder of PNG/JPEG
frames taken in natural name order (frame_2 before frame_10; other files are ignored). Each
frame's 468 face-mesh landmarks (index = mesh vertex = MediaPipe landmark 0..467; the 10 iris
points that some models add are left out) are written in px, origin top-left, y down, the
centre of pixel (i, j) at (i + 0.5, j + 0.5): MediaPipe's normalised (u, v) becomes
(u * width, v * height). A frame where no face is found has no rows, and so has a point
outside the span of the pixel centres ([0.5, width - 0.5] x [0.5, height - 0.5]), which the
project's flow could not follow. At the end it prints how many frames had no face.

--neutral-only writes frame 0 alone: the neutral points that
`estimate FRAMES --flow --tracks FILE` follows through the frames.

MediaPipe interface, by what the installed mediapipe has:
  * with --model FILE: the Face Landmarker of MediaPipe Tasks, which needs the model file
    face_landmarker.task (downloaded once, on a machine with a network, from
    https://storage.googleapis.com/mediapipe-models/face_landmarker/face_landmarker/float16/latest/face_landmarker.task);
  * without it: the legacy face mesh (mediapipe.solutions.face_mesh), whose model ships
    inside the mediapipe package (mediapipe 0.10.21 and earlier have it; later ones do not,
    and need --model).
Both run in video mode: a face found in one frame is tracked into the next.

The file is written next to --out under a temporary name and renamed into place; an existing
--out is replaced only when it is a tracks CSV (its first line `frame,index,x,y`), or with
--force. Exits non-zero, naming the file and what is wrong, on any error, and when no frame
had a face (or, with --neutral-only, frame 0 had none); then nothing is written.
"""
import argparse
import os
import re
import sys
import tempfile

HEADER = "frame,index,x,y"
MESH_POINTS = 468
IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg")
MODEL_URL = (
    "https://storage.googleapis.com/mediapipe-models/face_landmarker/face_landmarker/float16/latest/"
    "face_landmarker.task"
)


class Failure(Exception):
    """An error to print (it names the file and what is wrong) before exiting with status 1."""


def natural_key(name):
    """Digit runs compare as numbers, so frame_2 comes before frame_10."""
    return [(0, int(part), part) if part.isdigit() else (1, 0, part) for part in re.split(r"(\d+)", name) if part]


def list_frames(folder):
    names = [n for n in os.listdir(folder) if n.lower().endswith(IMAGE_EXTENSIONS)]
    names = [n for n in names if os.path.isfile(os.path.join(folder, n))]
    if not names:
        raise Failure(f"{folder}: no PNG or JPEG frames found")
    return [os.path.join(folder, n) for n in sorted(names, key=natural_key)]


def read_image(cv2, path, frame):
    image = cv2.imread(path, cv2.IMREAD_COLOR)
    if image is None:
        raise Failure(f"frame {frame} ({path}): not a PNG or JPEG image OpenCV can read")
    return image


def open_frames(cv2, source, limit):
    """The frames of source, at most limit, as an iterator of (frame number, BGR image, where
    it came from); the source is checked now, its frames read as the iterator goes."""
    if os.path.isdir(source):
        paths = list_frames(source)[:limit]
        return ((k, read_image(cv2, path, k), path) for k, path in enumerate(paths))
    if not os.path.exists(source):
        raise Failure(f"{source}: no such folder or file")
    if not os.path.isfile(source):
        raise Failure(f"{source}: not a folder of frames, a video or an image")
    if source.lower().endswith(IMAGE_EXTENSIONS):
        return iter([(0, read_image(cv2, source, 0), source)])
    capture = cv2.VideoCapture(source)
    if not capture.isOpened():
        raise Failure(f"{source}: not a video OpenCV can read (nor a folder of frames or a PNG/JPEG image)")
    return video_frames(capture, source, limit)


def video_frames(capture, source, limit):
    try:
        k = 0
        while limit is None or k < limit:
            ok, image = capture.read()
            if not ok:
                break
            yield k, image, f"{source} frame {k}"
            k += 1
        if k == 0:
            raise Failure(f"{source}: OpenCV opened it but read no frame from it")
    finally:
        capture.release()


def is_tracks_csv(path):
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            return f.readline(4096).strip() == HEADER
    except (OSError, UnicodeDecodeError):
        return False


def check_out(path, force):
    if os.path.isdir(path):
        raise Failure(f"{path}: --out is a folder; give the tracks CSV file to write")
    if os.path.exists(path) and not force and not is_tracks_csv(path):
        raise Failure(f"{path}: exists and is not a tracks CSV (its first line is not {HEADER}); not replaced without --force")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise Failure(f"{path}: its folder {folder} does not exist")


def import_mediapipe():
    try:
        import cv2
    except ImportError:
        raise Failure("OpenCV is not installed: pip install opencv-python-headless") from None
    try:
        import mediapipe as mp
    except ImportError:
        raise Failure("MediaPipe is not installed: pip install mediapipe") from None
    return cv2, mp


class LegacyFaceMesh:
    """mediapipe.solutions.face_mesh, its model inside the mediapipe package."""

    def __init__(self, mp):
        self.name = f"MediaPipe {mp.__version__} legacy face mesh"
        self.mesh = mp.solutions.face_mesh.FaceMesh(
            static_image_mode=False,
            max_num_faces=1,
            refine_landmarks=False,
            min_detection_confidence=0.5,
            min_tracking_confidence=0.5,
        )

    def landmarks(self, rgb, timestamp_ms):
        faces = self.mesh.process(rgb).multi_face_landmarks
        return [(p.x, p.y) for p in faces[0].landmark] if faces else None

    def close(self):
        self.mesh.close()


class TasksFaceLandmarker:
    """The Face Landmarker of MediaPipe Tasks, from a face_landmarker.task model file."""

    def __init__(self, mp, model):
        if not os.path.isfile(model):
            raise Failure(f"{model}: no such model file; {obtain_model()}")
        vision = mp.tasks.vision
        options = vision.FaceLandmarkerOptions(
            base_options=mp.tasks.BaseOptions(model_asset_path=model),
            running_mode=vision.RunningMode.VIDEO,
            num_faces=1,
        )
        try:
            self.landmarker = vision.FaceLandmarker.create_from_options(options)
        except (RuntimeError, ValueError) as e:
            raise Failure(f"{model}: MediaPipe cannot load it as a Face Landmarker model ({e}); {obtain_model()}") from None
        self.mp = mp
        self.name = f"MediaPipe {mp.__version__} Face Landmarker ({model})"

    def landmarks(self, rgb, timestamp_ms):
        image = self.mp.Image(image_format=self.mp.ImageFormat.SRGB, data=rgb)
        faces = self.landmarker.detect_for_video(image, timestamp_ms).face_landmarks
        return [(p.x, p.y) for p in faces[0]] if faces else None

    def close(self):
        self.landmarker.close()


def obtain_model():
    return (
        f"download face_landmarker.task on a machine with a network from {MODEL_URL} and pass its path with "
        "--model (or, without --model, install a mediapipe whose legacy face mesh ships its model: "
        "pip install mediapipe==0.10.21)"
    )


def make_detector(mp, model):
    if model is not None:
        if not hasattr(getattr(mp, "tasks", None), "vision"):
            raise Failure(f"MediaPipe {mp.__version__} has no Tasks API for --model; pip install --upgrade mediapipe")
        return TasksFaceLandmarker(mp, model)
    solutions = getattr(mp, "solutions", None)
    if solutions is not None and hasattr(solutions, "face_mesh"):
        return LegacyFaceMesh(mp)
    raise Failure(
        f"MediaPipe {mp.__version__} has no legacy face mesh (mediapipe.solutions.face_mesh); its Face Landmarker "
        f"needs the model file face_landmarker.task: {obtain_model()}"
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("input", help="video file, PNG/JPEG image, or folder of PNG/JPEG frames")
    parser.add_argument("--out", required=True, help="tracks CSV to write")
    parser.add_argument("--frames", type=int, metavar="N", help="stop after N frames")
    parser.add_argument("--neutral-only", action="store_true", help="write frame 0 alone (for estimate --flow --tracks)")
    parser.add_argument("--model", metavar="PATH", help="face_landmarker.task for MediaPipe Tasks' Face Landmarker")
    parser.add_argument("--force", action="store_true", help="replace --out even when it is not a tracks CSV")
    args = parser.parse_args()
    if args.frames is not None and args.frames < 1:
        parser.error(f"--frames {args.frames}: give at least 1")
    limit = 1 if args.neutral_only else args.frames
    try:
        run(args, limit)
    except Failure as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        print("interrupted; nothing written", file=sys.stderr)
        sys.exit(130)


def run(args, limit):
    check_out(args.out, args.force)
    cv2, mp = import_mediapipe()
    frames_in = open_frames(cv2, args.input, limit)
    detector = make_detector(mp, args.model)
    folder = os.path.dirname(os.path.abspath(args.out))
    temp = tempfile.NamedTemporaryFile(
        "w", dir=folder, prefix="." + os.path.basename(args.out) + ".", suffix=".tmp", delete=False, newline="\n"
    )
    try:
        try:
            with temp:
                frames, faceless, outside = write_tracks(cv2, detector, frames_in, temp)
        finally:
            detector.close()
        if frames - len(faceless) == 0:
            raise Failure(f"{args.input}: no face found in {'frame 0' if frames == 1 else f'any of its {frames} frames'}")
        if args.neutral_only and faceless:
            raise Failure(f"{args.input}: no face found in frame 0, the neutral frame")
        os.replace(temp.name, args.out)
    except BaseException:
        try:
            os.unlink(temp.name)
        except OSError:
            pass
        raise
    print(f"{detector.name}: wrote {args.out}, {frames} frames, {frames - len(faceless)} with a face")
    if outside:
        print(f"{outside} point-frames outside the image's pixel centres were left out")
    shown = ", ".join(str(k) for k in faceless[:20]) + (", ..." if len(faceless) > 20 else "")
    print(f"{len(faceless)} frames had no face" + (f": {shown}" if faceless else ""))


def write_tracks(cv2, detector, frames_in, out):
    """Writes the rows of every frame; returns (frames read, frames without a face, points left out)."""
    out.write(HEADER + "\n")
    size = None
    faceless = []
    outside = 0
    frames = 0
    for k, image, where in frames_in:
        height, width = image.shape[:2]
        if size is None:
            size = (width, height)
        elif size != (width, height):
            raise Failure(f"{where}: {width}x{height} px, but frame 0 is {size[0]}x{size[1]} px")
        rgb = cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
        # Video mode needs increasing timestamps: those of 30 frames/s (the rate does not matter).
        points = detector.landmarks(rgb, k * 1000 // 30)
        frames += 1
        if points is None:
            faceless.append(k)
            continue
        if len(points) < MESH_POINTS:
            raise Failure(f"{where}: MediaPipe gave {len(points)} landmarks, not the face mesh's {MESH_POINTS}")
        rows = []
        for index, (u, v) in enumerate(points[:MESH_POINTS]):
            x, y = u * width, v * height
            if 0.5 <= x <= width - 0.5 and 0.5 <= y <= height - 0.5:
                rows.append(f"{k},{index},{x:.4f},{y:.4f}\n")
            else:
                outside += 1
        out.write("".join(rows))
    return frames, faceless, outside


if __name__ == "__main__":
    main()
