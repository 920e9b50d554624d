"""Contact sheets of the bundled landmark annotations, for checking them by eye.

Draws every annotated landmark of the race-horse clip (or the gallop plate) on
its frame: points with their names, the near (left, far from the camera) limb
chains in blue, the off (right, toward the camera) chains in red, estimated
points (likelihood < 1) as hollow circles, hooves in ground contact ringed in
green, and optionally the Otsu outline in yellow. Run::

    python docs/annotation_sheets.py race_horse out.png [--zoom legs] [--outline]
    python docs/annotation_sheets.py gallop_plate out.png

and look at the PNG.
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np

CHAINS = {
    "near": (["Nearknee", "Nearfrontfetlock", "Nearfrontfoot"],
             ["Nearhindhock", "Nearhindfetlock", "Nearhindfoot"]),
    "off": (["Elbow", "Offknee", "Offfrontfetlock", "Offfrontfoot"],
            ["Stifle", "Offhindhock", "Offhindfetlock", "Offhindfoot"]),
    "body": (["Nose", "Eye"], ["Wither", "Midshoulder", "Shoulder"], ["Hip", "Ischium"],
             ["Elbow", "Girth"]),
}
COLOURS = {"near": (40, 90, 255), "off": (255, 40, 40), "body": (230, 160, 0)}
SHORT = {"Nearknee": "NK", "Nearfrontfetlock": "NFf", "Nearfrontfoot": "NFh", "Offknee": "OK",
         "Offfrontfetlock": "OFf", "Offfrontfoot": "OFh", "Nearhindhock": "NHk",
         "Nearhindfetlock": "NHf", "Nearhindfoot": "NHh", "Offhindhock": "OHk",
         "Offhindfetlock": "OHf", "Offhindfoot": "OHh"}


def draw_frame(image, tracks, row, contacts=None, outline=None, scale=1.0, names=True):
    """Draw the landmarks of one row of ``tracks`` on ``image`` (RGB uint8), returns a copy."""
    img = np.ascontiguousarray(image.copy())
    if scale != 1.0:
        img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
    pts = tracks.points[row] * scale
    lik = tracks.likelihood[row]
    idx = {b: i for i, b in enumerate(tracks.bodyparts)}
    if outline is not None:
        for c in outline:
            cv2.polylines(img, [np.round(c * scale).astype(np.int32)], True, (240, 220, 0), 1)
    for side, chains in CHAINS.items():
        for chain in chains:
            q = [pts[idx[b]] for b in chain if b in idx and np.isfinite(pts[idx[b]]).all()]
            for a, b in zip(q[:-1], q[1:], strict=True):
                cv2.line(img, tuple(np.round(a).astype(int)), tuple(np.round(b).astype(int)),
                         COLOURS[side], 1, cv2.LINE_AA)
    for b, i in idx.items():
        p = pts[i]
        if not np.isfinite(p).all():
            continue
        side = "near" if b.startswith("Near") else "off" if b.startswith("Off") else "body"
        c = tuple(np.round(p).astype(int))
        cv2.circle(img, c, 3, COLOURS[side], -1 if lik[i] >= 1 else 1, cv2.LINE_AA)
        if contacts is not None and b in contacts and contacts[b]:
            cv2.circle(img, c, 8, (0, 200, 0), 2, cv2.LINE_AA)
        if names:
            cv2.putText(img, SHORT.get(b, b[:4]), (c[0] + 4, c[1] - 3), cv2.FONT_HERSHEY_SIMPLEX,
                        0.35, COLOURS[side], 1, cv2.LINE_AA)
    return img


def sheet(source: str, out: str, zoom: str = "all", outline: bool = False, cols: int = 3):
    """Write a contact sheet PNG of the ``"race_horse"`` or ``"gallop_plate"`` annotations."""
    import fauna_nb.data as d

    if source == "race_horse":
        tracks = d.race_horse_landmarks()
        video = d.race_horse()
        contacts = d.race_horse_contacts()
        frames = list(tracks.frame_labels or range(tracks.n_frames))
        get = lambda f: np.asarray(video[int(f)])  # noqa: E731
        out_fn = d.race_horse_outline
    else:
        tracks = d.gallop_plate_landmarks()
        video = d.gallop_plate()
        contacts = d.gallop_plate_contacts()
        frames = list(range(tracks.n_frames))
        get = lambda f: np.asarray(video[int(f)])  # noqa: E731
        out_fn = d.gallop_plate_outline
    tiles = []
    for r, f in enumerate(frames):
        img = get(f)
        cont = {k: int(contacts.loc[int(f), k]) for k in contacts.columns}
        ol = out_fn(int(f)) if outline else None
        scale = 1.0
        if zoom == "legs":
            h = img.shape[0]
            y0 = int(h * 0.45)
            t = draw_frame(img, tracks, r, cont, ol, 1.0)[y0:]
        else:
            t = draw_frame(img, tracks, r, cont, ol, scale)
        t = t.copy()
        cv2.putText(t, f"{source} {f}", (5, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 2)
        tiles.append(t)
    h = max(t.shape[0] for t in tiles)
    w = max(t.shape[1] for t in tiles)
    tiles = [np.pad(t, ((0, h - t.shape[0]), (0, w - t.shape[1]), (0, 0)), constant_values=255)
             for t in tiles]
    while len(tiles) % cols:
        tiles.append(np.full_like(tiles[0], 255))
    rows = [np.hstack(tiles[i:i + cols]) for i in range(0, len(tiles), cols)]
    img = np.vstack(rows)
    cv2.imwrite(out, cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("source", choices=["race_horse", "gallop_plate"])
    ap.add_argument("out")
    ap.add_argument("--zoom", choices=["all", "legs"], default="all")
    ap.add_argument("--outline", action="store_true")
    ap.add_argument("--cols", type=int, default=3)
    a = ap.parse_args()
    print(sheet(a.source, a.out, a.zoom, a.outline, a.cols))
