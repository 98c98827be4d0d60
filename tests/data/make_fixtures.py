#!/usr/bin/python3
"""Makes the small fixture files the io tests read. Run once with Debian's python3-numpy
(apt-get install python3-numpy); the outputs are committed (a few KB), the tests never run this.

    /usr/bin/python3 tests/data/make_fixtures.py tests/data
"""
import json
import os
import struct
import sys
import zlib

import numpy as np


def png(path, pixels):
    """Minimal PNG writer: pixels is (H, W) or (H, W, 3) uint8 / uint16."""
    a = np.asarray(pixels)
    h, w = a.shape[:2]
    channels = 1 if a.ndim == 2 else a.shape[2]
    depth = 16 if a.dtype == np.uint16 else 8
    colour_type = {1: 0, 3: 2, 4: 6}[channels]
    raw = b""
    rows = a.astype(">u2" if depth == 16 else "u1").reshape(h, -1)
    for r in rows:
        raw += b"\x00" + r.tobytes()

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, colour_type, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw)))
        f.write(chunk(b"IEND", b""))


def main(out):
    rng = np.random.default_rng(42)
    npy = os.path.join(out, "npy")
    os.makedirs(npy, exist_ok=True)
    base = np.arange(12, dtype=np.float64).reshape(3, 4) * 0.5 - 1.0  # [[-1, -0.5, 0, 0.5], ...]
    np.save(os.path.join(npy, "f4_c.npy"), base.astype("<f4"))
    np.save(os.path.join(npy, "f8_fortran.npy"), np.asfortranarray(base.astype("<f8")))
    np.save(os.path.join(npy, "i2_big.npy"), (base * 2).astype(">i2"))
    np.save(os.path.join(npy, "u1.npy"), np.arange(12, dtype=np.uint8).reshape(3, 4))
    np.save(os.path.join(npy, "b1.npy"), (np.arange(12).reshape(3, 4) % 3 == 0))
    np.save(os.path.join(npy, "f2.npy"), base.astype("<f2"))
    np.save(os.path.join(npy, "i8_3d_fortran.npy"), np.asfortranarray(np.arange(24, dtype="<i8").reshape(2, 3, 4)))
    with open(os.path.join(npy, "u4_v2.npy"), "wb") as f:
        np.lib.format.write_array(f, np.arange(12, dtype="<u4").reshape(3, 4), version=(2, 0))
    with open(os.path.join(npy, "f4_v3.npy"), "wb") as f:
        np.lib.format.write_array(f, base.astype("<f4"), version=(3, 0))
    np.save(os.path.join(npy, "complex.npy"), np.zeros(3, dtype=np.complex64))  # unsupported dtype

    # Tracks in the published forms: 3 points, frames 0, 10, 20.
    tracks = os.path.join(out, "tracks")
    os.makedirs(tracks, exist_ok=True)
    gt = {
        "000000": np.array([[10, 20, 1], [30, 40, 1], [50, 60, 0]]),
        "000010": np.array([[11, 21, 1], [31, 41, 0], [51, 61, 1]]),
        "000020": np.array([[12, 22, 1], [32, 42, 1], [52, 62, 1]]),
    }
    other = {k: v + np.array([1, 1, 0]) for k, v in gt.items()}
    np.save(os.path.join(tracks, "gt_dict.npy"), {"gt": gt, "super": other}, allow_pickle=True)
    fp2 = np.zeros((3, 3, 2), dtype=np.float32)
    for f, k in enumerate(sorted(gt)):
        for p in range(3):
            if gt[k][p, 2]:
                fp2[f, p] = gt[k][p, :2]
    np.save(os.path.join(tracks, "tracks_fp2_fortran.npy"), np.asfortranarray(fp2))
    np.save(os.path.join(tracks, "frame_ids.npy"), np.array([0, 10, 20], dtype=np.int64))
    via = {}
    for k in sorted(gt):
        regions = []
        for p in range(3):
            if gt[k][p, 2]:
                regions.append({"shape_attributes": {"name": "point", "cx": int(gt[k][p, 0]), "cy": int(gt[k][p, 1])},
                                "region_attributes": {"id": str(p)}})
        name = k + "-left.png"
        via[name + "1234"] = {"filename": name, "size": 1234, "regions": regions, "file_attributes": {}}
    with open(os.path.join(tracks, "via.json"), "w") as f:
        json.dump(via, f, indent=1)

    # A 16x12 dataset in the Python-SuPer layout: 3 frames, 3 classes (beef, chicken, tool).
    root = os.path.join(out, "python_super_mini")
    for d in ["rgb", "depth", "seg/deeplabv3", "seg/tissue"]:
        os.makedirs(os.path.join(root, d), exist_ok=True)
    h, w = 12, 16
    for i in range(3):
        rgb = rng.integers(0, 255, size=(h, w, 3), dtype=np.uint8)
        png(os.path.join(root, "rgb", f"{i:06d}-left.png"), rgb)
        png(os.path.join(root, "rgb", f"{i:06d}-right.png"), rgb[:, ::-1])
        disp = np.full((h, w), 0.02 + 0.001 * i, dtype=np.float32)
        disp[0, 0] = 0.0  # farthest possible
        np.save(os.path.join(root, "depth", f"{i:06d}.npy"), disp)
        scores = np.zeros((3, h, w), dtype=np.float32)  # logits, not probabilities
        scores[0, :, : w // 2] = 4.0
        scores[1, :, w // 2:] = 4.0
        scores[2, : h // 4, :] = 8.0
        np.save(os.path.join(root, "seg", "deeplabv3", f"{i:06d}-left.npy"), scores)
        tissue = np.full((h, w), 255, dtype=np.uint8)
        tissue[: h // 4, :] = 0
        png(os.path.join(root, "seg", "tissue", f"{i:06d}-left.png"), tissue)
    np.save(os.path.join(root, "gt_tracks.npy"), {"gt": {k: v // np.array([5, 5, 1]) for k, v in gt.items()}}, allow_pickle=True)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(__file__))
