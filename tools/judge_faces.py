#!/usr/bin/python3
"""An independent judge of camo's difficulty presets: can OpenCV's stock Viola-Jones face
detectors still find a face hidden by `camo generate`?

The figure is the face of the public-domain astronaut portrait shipped with python3-skimage
(Eileen Collins, NASA), cut out with a binary elliptical mask. It is placed at fixed spots on
every bg_*.jpg of the shared data directory and on the bundled sample background, and each spot
is rendered four ways: the face pasted as is (composited here, the top end), and camo generate
at --difficulty easy, medium and hard with default options. Both stock cascades
(haarcascade_frontalface_default.xml, haarcascade_frontalface_alt2.xml) run on the grey
output; the face counts as found at a spot when a detection has IoU >= 0.3 with the true face
box. Every other detection is a false alarm, counted separately (with the bare background's own
false alarms for comparison).

Targets (the issue's): easy found at >= 80% of spots, hard at <= 20%, easy >= medium >= hard
("found" = by either detector). --check exits 1 when one is missed.

    /usr/bin/python3 tools/judge_faces.py --cli build-judge/examples/camo [--data DIR]
        [--work DIR] [--jobs N] [--json FILE] [--check] [--extra-args "ARGS"]

tools/judge_faces.sh builds the CLI first (and installs the Debian packages) and runs this.
Exit codes: 0 ok (or targets missed without --check), 1 a target missed (--check), 2 usage,
3 a camo run failed, 4 the judge's own set-up is invalid (the detectors miss the clean face).
"""

import argparse
import concurrent.futures
import glob
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

try:
    import cv2
    import numpy as np
except ImportError as e:  # the python3 first on PATH may lack them
    sys.exit(f"judge_faces: {e}: run with /usr/bin/python3 and install python3-opencv "
             "opencv-data python3-skimage (tools/judge_faces.sh does both)")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASCADE_DIRS = ["/usr/share/opencv4/haarcascades", "/usr/share/opencv/haarcascades"]
DETECTORS = [("default", "haarcascade_frontalface_default.xml"),
             ("alt2", "haarcascade_frontalface_alt2.xml")]
VERSIONS = ["pasted", "easy", "medium", "hard"]

# The face figure, in the 512x512 astronaut image: an ellipse centred on (224, 110) with
# semi-axes 60 x 78 px, i.e. the crop x 164..284, y 32..188 (120 x 156 px): the face, the hair
# down from the crown and the chin. The face box inside that crop is where both stock cascades
# put it on the crop (default and alt2 both give x 14, y 36, 92 x 92 at scaleFactor 1.05,
# minNeighbors 4), fixed here so the truth does not move with the detectors' parameters.
ELLIPSE_CX, ELLIPSE_CY, ELLIPSE_AX, ELLIPSE_AY = 224, 110, 60, 78
FACE_BOX_IN_CROP = (14.0, 36.0, 92.0, 92.0)  # x, y, w, h in source crop pixels

# Face size: the face box's height in output pixels is 20% of the background's shorter side,
# clamped to 110..160 px (so 110 on the 512x375 sample and the 1024x484 Alps, 160 on the large
# photos): big enough that both cascades find the pasted face everywhere.
FACE_FRACTION, FACE_MIN, FACE_MAX = 0.20, 110, 160

# Spots: fixed fractions of the background (figure centre), three per background, pulled in
# where needed so the figure stays MARGIN px clear of the border.
SPOTS = [(0.28, 0.58), (0.50, 0.42), (0.72, 0.62)]
MARGIN = 8

# Detector parameters (fixed; sizes relative to the expected face box height H).
SCALE_FACTOR, MIN_NEIGHBORS, MIN_SIZE_FRAC, MAX_SIZE_FRAC = 1.05, 4, 0.5, 2.0
IOU_FOUND = 0.3

TARGET_EASY_MIN, TARGET_HARD_MAX = 0.80, 0.20


def find_cascade(name):
    for d in CASCADE_DIRS:
        p = os.path.join(d, name)
        if os.path.isfile(p):
            return p
    sys.exit(f"judge_faces: {name} not found in {CASCADE_DIRS}: apt-get install opencv-data")


def load_astronaut():
    """RGB uint8 512x512: skimage.data.astronaut(), or the file in the package."""
    try:
        from skimage import data
        return np.ascontiguousarray(data.astronaut())
    except Exception:  # noqa: BLE001 - fall back to the file itself
        for p in glob.glob("/usr/lib/python3/dist-packages/skimage/data/astronaut.png"):
            im = cv2.imread(p, cv2.IMREAD_COLOR)
            if im is not None:
                return cv2.cvtColor(im, cv2.COLOR_BGR2RGB)
    sys.exit("judge_faces: cannot load the astronaut image: apt-get install python3-skimage")


def iou(a, b):
    ax, ay, aw, ah = a
    bx, by, bw, bh = b
    ix = max(0.0, min(ax + aw, bx + bw) - max(ax, bx))
    iy = max(0.0, min(ay + ah, by + bh) - max(ay, by))
    inter = ix * iy
    union = aw * ah + bw * bh - inter
    return inter / union if union > 0 else 0.0


class Detectors:
    def __init__(self):
        self.cascades = []
        for name, fname in DETECTORS:
            c = cv2.CascadeClassifier(find_cascade(fname))
            if c.empty():
                sys.exit(f"judge_faces: cannot load {fname}")
            self.cascades.append((name, c))

    def detect(self, grey, face_h):
        """{detector name: [(x, y, w, h), ...]} for a uint8 grey image."""
        lo = int(round(MIN_SIZE_FRAC * face_h))
        hi = int(round(MAX_SIZE_FRAC * face_h))
        out = {}
        for name, c in self.cascades:
            r = c.detectMultiScale(grey, scaleFactor=SCALE_FACTOR, minNeighbors=MIN_NEIGHBORS,
                                   minSize=(lo, lo), maxSize=(hi, hi))
            out[name] = [tuple(float(v) for v in b) for b in (r if len(r) else [])]
        return out


def make_figure(astro, face_h):
    """(RGBA figure, binary mask, face box in figure pixels) with the face box face_h tall."""
    x0, y0 = ELLIPSE_CX - ELLIPSE_AX, ELLIPSE_CY - ELLIPSE_AY
    crop = astro[y0:ELLIPSE_CY + ELLIPSE_AY, x0:ELLIPSE_CX + ELLIPSE_AX]
    s = face_h / FACE_BOX_IN_CROP[3]
    # even sizes: at scale 1 the CLI then maps figure pixels 1:1 onto background pixels
    w = 2 * int(round(crop.shape[1] * s / 2))
    h = 2 * int(round(crop.shape[0] * s / 2))
    sx, sy = w / crop.shape[1], h / crop.shape[0]
    rgb = cv2.resize(crop, (w, h), interpolation=cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR)
    yy, xx = np.mgrid[0:h, 0:w]
    mask = ((xx + 0.5 - w / 2) / (w / 2)) ** 2 + ((yy + 0.5 - h / 2) / (h / 2)) ** 2 <= 1.0
    rgba = np.dstack([rgb, np.where(mask, 255, 0).astype(np.uint8)])
    fx, fy, fw, fh = FACE_BOX_IN_CROP
    return rgba, mask, (fx * sx, fy * sy, fw * sx, fh * sy)


def check_figure(det, rgba, mask, face_box, face_h, label):
    """Both cascades must find the face on the figure itself (over mid grey, padded)."""
    pad = int(face_h // 2)
    grey = cv2.cvtColor(np.ascontiguousarray(rgba[:, :, :3]), cv2.COLOR_RGB2GRAY)
    grey = np.where(mask, grey, 128).astype(np.uint8)
    grey = cv2.copyMakeBorder(grey, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=128)
    box = (face_box[0] + pad, face_box[1] + pad, face_box[2], face_box[3])
    res = det.detect(grey, face_h)
    best = {}
    for name, boxes in res.items():
        best[name] = max([iou(b, box) for b in boxes], default=0.0)
        if best[name] < 0.5:
            print(f"judge_faces: the {name} cascade does not find the clean face on the {label} "
                  f"figure (best IoU {best[name]:.2f} with the face box): set-up invalid",
                  file=sys.stderr)
            sys.exit(4)
    return best


def spot_centres(bw, bh, fw, fh):
    out = []
    for fx, fy in SPOTS:
        cx = int(round(fx * bw))
        cy = int(round(fy * bh))
        cx = min(max(cx, fw // 2 + MARGIN), bw - fw // 2 - MARGIN)
        cy = min(max(cy, fh // 2 + MARGIN), bh - fh // 2 - MARGIN)
        out.append((fx, fy, cx, cy))
    return out


def read_grey(path):
    """The image's grey levels, always by cv2.cvtColor (IMREAD_GRAYSCALE decodes a JPEG to grey
    with libjpeg's own conversion, which differs by a level here and there)."""
    im = cv2.imread(path, cv2.IMREAD_COLOR)
    if im is None:
        sys.exit(f"judge_faces: cannot read {path}")
    return cv2.cvtColor(im, cv2.COLOR_BGR2GRAY)


def write_png(path, rgb):
    if not cv2.imwrite(path, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR if rgb.shape[2] == 3
                                          else cv2.COLOR_RGBA2BGRA)):
        sys.exit(f"judge_faces: cannot write {path}")


def run_generate(cli, job, extra):
    cmd = [cli, "generate", "--background", job["background"], "--figure", job["figure"],
           "--at", f"{job['cx']},{job['cy']}", "--difficulty", job["version"],
           "--output", job["output"], "--answer-key", job["key"], "--report", job["report"],
           "--quiet"] + extra
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True)
    return p.returncode, p.stderr, time.monotonic() - t0, cmd


def judge(args):
    t_start = time.monotonic()
    cv2.setNumThreads(1)  # the machine is shared; the detectors' results do not depend on it
    cli = os.path.abspath(args.cli)
    if not (os.path.isfile(cli) and os.access(cli, os.X_OK)):
        print(f"judge_faces: no camo CLI at {cli} (build target camo_cli, or give --cli)",
              file=sys.stderr)
        return 2
    backgrounds = sorted(glob.glob(os.path.join(args.data, "bg_*.jpg")))
    if not backgrounds:
        print(f"judge_faces: warning: no bg_*.jpg in {args.data}: only the bundled sample",
              file=sys.stderr)
    sample = os.path.join(ROOT, "examples", "assets", "background.png")
    backgrounds.append(sample)
    extra = shlex.split(args.extra_args) if args.extra_args else []

    work_tmp = None
    if args.work:
        work = os.path.abspath(args.work)
        os.makedirs(work, exist_ok=True)
    else:
        work = work_tmp = tempfile.mkdtemp(prefix="camo-judge-")

    det = Detectors()
    astro = load_astronaut()
    # the clean face at the source size, then at every size used below
    rgba0, mask0, box0 = make_figure(astro, FACE_BOX_IN_CROP[3])
    clean = {"source": check_figure(det, rgba0, mask0, box0, FACE_BOX_IN_CROP[3], "source-size")}

    figures = {}  # face_h -> (path, rgba, mask, face_box)
    spots, jobs = [], []
    bg_alone = {}
    for bg_path in backgrounds:
        bgr = cv2.imread(bg_path, cv2.IMREAD_COLOR)
        if bgr is None:
            print(f"judge_faces: cannot read {bg_path}", file=sys.stderr)
            return 2
        bg = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        bh, bw = bg.shape[:2]
        face_h = int(min(max(round(FACE_FRACTION * min(bw, bh)), FACE_MIN), FACE_MAX))
        if face_h not in figures:
            rgba, mask, fbox = make_figure(astro, face_h)
            clean[f"{face_h}px"] = check_figure(det, rgba, mask, fbox, face_h, f"{face_h} px")
            fpath = os.path.join(work, f"face_{face_h}.png")
            write_png(fpath, rgba)
            figures[face_h] = (fpath, rgba, mask, fbox)
        fpath, rgba, mask, fbox = figures[face_h]
        fh, fw = mask.shape
        if fw + 2 * MARGIN > bw or fh + 2 * MARGIN > bh:
            print(f"judge_faces: {bg_path} ({bw}x{bh}) is too small for a {fw}x{fh} figure",
                  file=sys.stderr)
            return 2
        name = os.path.splitext(os.path.basename(bg_path))[0]
        if bg_path == sample:
            name = "sample"
        # the background's own false alarms (no face anywhere), at this spot's sizes
        alone = det.detect(read_grey(bg_path), face_h)
        bg_alone[name] = {k: len(v) for k, v in alone.items()}
        for i, (fx, fy, cx, cy) in enumerate(spot_centres(bw, bh, fw, fh)):
            sid = f"{name}#{i + 1}"
            ox, oy = cx - fw // 2, cy - fh // 2
            spot = {"id": sid, "background": bg_path, "size": [bw, bh], "fraction": [fx, fy],
                    "at": [cx, cy], "figure_size": [fw, fh], "face_h": face_h,
                    "face_box": [ox + fbox[0], oy + fbox[1], fbox[2], fbox[3]],
                    "placed": [ox, oy], "versions": {}}
            stem = os.path.join(work, f"{name}_{i + 1}")
            pasted = bg.copy()
            region = pasted[oy:oy + fh, ox:ox + fw]
            region[mask] = rgba[:, :, :3][mask]
            write_png(stem + "_pasted.png", pasted)
            spot["versions"]["pasted"] = {"output": stem + "_pasted.png"}
            for v in VERSIONS[1:]:
                job = {"spot": spot, "version": v, "background": bg_path, "figure": fpath,
                       "cx": cx, "cy": cy, "output": f"{stem}_{v}.png",
                       "key": f"{stem}_{v}_key.png", "report": f"{stem}_{v}_report.json"}
                jobs.append(job)
            spots.append(spot)

    print(f"judge_faces: {len(spots)} spots on {len(backgrounds)} backgrounds, "
          f"{len(jobs)} camo runs ({args.jobs} at a time), work dir {work}", flush=True)
    t_gen = time.monotonic()
    failures = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as ex:
        futs = {ex.submit(run_generate, cli, j, extra): j for j in jobs}
        for f in concurrent.futures.as_completed(futs):
            j = futs[f]
            rc, err, secs, cmd = f.result()
            j["spot"]["versions"][j["version"]] = {"output": j["output"], "key": j["key"],
                                                   "report": j["report"], "seconds": secs,
                                                   "exit": rc}
            if rc != 0:
                failures.append((j, rc, err, cmd))
    gen_secs = time.monotonic() - t_gen
    if failures:
        for j, rc, err, cmd in failures:
            print(f"judge_faces: camo failed (exit {rc}): {shlex.join(cmd)}\n{err.strip()}",
                  file=sys.stderr)
        return 3

    # detection
    notes = []
    for spot in spots:
        fpath, rgba, mask, fbox = figures[spot["face_h"]]
        fh, fw = mask.shape
        m_ys, m_xs = np.nonzero(mask)
        for v in VERSIONS:
            rec = spot["versions"][v]
            box = list(spot["face_box"])
            if v != "pasted":
                key = cv2.imread(rec["key"], cv2.IMREAD_GRAYSCALE)
                ys, xs = np.nonzero(key)
                if len(xs) == 0:
                    print(f"judge_faces: empty answer key {rec['key']}", file=sys.stderr)
                    return 3
                kbox = [int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1]
                ox, oy = spot["placed"]
                ebox = [ox + int(m_xs.min()), oy + int(m_ys.min()),
                        ox + int(m_xs.max()) + 1, oy + int(m_ys.max()) + 1]
                if kbox != ebox:
                    # e.g. --extra-args with --refine: take the placement from the answer key
                    dx, dy = kbox[0] - ebox[0], kbox[1] - ebox[1]
                    box = [box[0] + dx, box[1] + dy, box[2], box[3]]
                    notes.append(f"{spot['id']} {v}: answer key box {kbox} != placed {ebox}; "
                                 f"face box shifted by ({dx}, {dy})")
                rec["key_box"] = kbox
            rec["face_box"] = box
            res = det.detect(read_grey(rec["output"]), spot["face_h"])
            rec["found"], rec["false_alarms"], rec["best_iou"] = {}, {}, {}
            for name, boxes in res.items():
                ious = [iou(b, box) for b in boxes]
                rec["found"][name] = any(x >= IOU_FOUND for x in ious)
                rec["false_alarms"][name] = sum(1 for x in ious if x < IOU_FOUND)
                rec["best_iou"][name] = round(max(ious, default=0.0), 3)
                rec.setdefault("detections", {})[name] = boxes
            rec["found"]["either"] = any(rec["found"][n] for n, _ in DETECTORS)

    # ---- report
    names = [n for n, _ in DETECTORS]
    print()
    print(f"face found (IoU >= {IOU_FOUND} with the true face box): D = {names[0]}, "
          f"A = {names[1]}, '-' = missed; fa = false alarms elsewhere ({names[0]}/{names[1]})")
    hdr = f"{'spot':<26} {'at':>10} {'face':>5} " + " ".join(f"{v:^16}" for v in VERSIONS)
    print(hdr)
    print("-" * len(hdr))
    for spot in spots:
        cells = []
        for v in VERSIONS:
            r = spot["versions"][v]
            mark = ("D" if r["found"][names[0]] else "-") + ("A" if r["found"][names[1]] else "-")
            fa = f"{r['false_alarms'][names[0]]}/{r['false_alarms'][names[1]]}"
            cells.append(f"{mark} {'yes' if r['found']['either'] else 'no':<3} fa {fa:<4}")
        at = f"{spot['at'][0]},{spot['at'][1]}"
        print(f"{spot['id']:<26} {at:>10} {spot['face_h']:>5} " + " ".join(cells))

    n = len(spots)
    rates = {}
    print()
    print(f"{'version':<8} " + " ".join(f"{k:>14}" for k in names + ["either"])
          + f" {'false alarms':>14}")
    for v in VERSIONS:
        rates[v] = {}
        for k in names + ["either"]:
            c = sum(1 for s in spots if s["versions"][v]["found"][k])
            rates[v][k] = {"found": c, "spots": n, "rate": c / n}
        fa = {k: sum(s["versions"][v]["false_alarms"][k] for s in spots) for k in names}
        rates[v]["false_alarms"] = fa
        print(f"{v:<8} " + " ".join(
            f"{rates[v][k]['found']:>3}/{n} {100 * rates[v][k]['rate']:5.1f}%" for k in
            names + ["either"]) + f" {fa[names[0]]:>6}/{fa[names[1]]:<7}")
    alone_tot = {k: sum(b[k] for b in bg_alone.values()) for k in names}
    print(f"backgrounds alone ({len(bg_alone)}, no face): false alarms "
          f"{alone_tot[names[0]]}/{alone_tot[names[1]]} "
          f"({', '.join(f'{b} {c[names[0]]}/{c[names[1]]}' for b, c in bg_alone.items())})")
    for note in notes:
        print(f"note: {note}")

    e, m, h = (rates[v]["either"]["rate"] for v in ("easy", "medium", "hard"))
    targets = [
        {"name": "easy found >= 80%", "value": e, "ok": e >= TARGET_EASY_MIN},
        {"name": "hard found <= 20%", "value": h, "ok": h <= TARGET_HARD_MAX},
        {"name": "monotone easy >= medium >= hard", "value": [e, m, h], "ok": e >= m >= h},
    ]
    print()
    print("targets (found by either detector):")
    for t in targets:
        val = t["value"]
        shown = (" >= ".join(f"{100 * x:.1f}%" for x in val) if isinstance(val, list)
                 else f"{100 * val:.1f}%")
        print(f"  {'ok  ' if t['ok'] else 'MISS'} {t['name']:<34} ({shown})")
    if rates["pasted"]["either"]["rate"] < 0.9:
        print(f"warning: the pasted face is found at only "
              f"{100 * rates['pasted']['either']['rate']:.0f}% of spots: the judge's top end is weak")
    wall = time.monotonic() - t_start
    gen_times = [s["versions"][v]["seconds"] for s in spots for v in VERSIONS[1:]]
    print(f"wall time {wall:.1f} s ({len(jobs)} camo runs: {gen_secs:.1f} s wall, "
          f"{sum(gen_times):.1f} s summed, jobs {args.jobs})")
    all_ok = all(t["ok"] for t in targets)

    if args.json:
        doc = {
            "cli": cli, "extra_args": extra, "data": os.path.abspath(args.data),
            "work": None if work_tmp else work,
            "params": {"detectors": dict(DETECTORS), "scale_factor": SCALE_FACTOR,
                       "min_neighbors": MIN_NEIGHBORS, "min_size": f"{MIN_SIZE_FRAC} H",
                       "max_size": f"{MAX_SIZE_FRAC} H", "match": f"IoU >= {IOU_FOUND}",
                       "ellipse": [ELLIPSE_CX, ELLIPSE_CY, ELLIPSE_AX, ELLIPSE_AY],
                       "face_box_in_crop": FACE_BOX_IN_CROP,
                       "face_h": f"clamp({FACE_FRACTION} * shorter side, {FACE_MIN}, {FACE_MAX})",
                       "spots": SPOTS},
            "clean_face_best_iou": clean,
            "spots": [{k: v for k, v in s.items()} for s in spots],
            "rates": rates, "background_alone_false_alarms": bg_alone,
            "targets": targets, "targets_met": all_ok, "notes": notes,
            "wall_seconds": wall, "generate_wall_seconds": gen_secs,
        }
        if work_tmp:  # the files are deleted below: do not point at them
            for s in doc["spots"]:
                for r in s["versions"].values():
                    for k in ("output", "key", "report"):
                        r.pop(k, None)
        with open(args.json, "w") as f:
            json.dump(doc, f, indent=1)
        print(f"numbers written to {args.json}")
    if work_tmp:
        shutil.rmtree(work_tmp, ignore_errors=True)
    if args.check and not all_ok:
        print("judge_faces: a target is missed (--check)", file=sys.stderr)
        return 1
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cli", default=os.path.join(ROOT, "build-judge", "examples", "camo"),
                    help="the camo binary (default build-judge/examples/camo)")
    ap.add_argument("--data", default=os.path.join(os.path.dirname(ROOT), "shared", "data"),
                    help="directory with the bg_*.jpg backgrounds (default ../shared/data)")
    ap.add_argument("--work", help="keep the images, answer keys and reports here "
                                   "(default: a temporary directory, deleted)")
    ap.add_argument("--jobs", type=int, default=1, help="parallel camo runs (default 1)")
    ap.add_argument("--json", help="write the numbers to this file")
    ap.add_argument("--check", action="store_true", help="exit 1 when a target is missed")
    ap.add_argument("--extra-args", default="",
                    help="extra arguments appended to every camo generate (one string, split "
                         "like a shell does), e.g. --extra-args '--seed 2' or --extra-args=--warp")
    args = ap.parse_args()
    if args.jobs < 1:
        ap.error("--jobs must be >= 1")
    sys.exit(judge(args))


if __name__ == "__main__":
    main()
