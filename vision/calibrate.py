"""Build a colour table from labelled frames (what ``ers7 vision calibrate`` runs).

Labelled frames are (YUV image, class-label image) pairs, labels being indices into
:data:`vision.colour_table.CLASSES`.  Every pixel votes for its class in its YUV cell; the votes
are smoothed over neighbouring cells (a Gaussian in cell units, so colours a little off the
training data -- noise, lighting, blur -- still classify), and each cell takes the class with
most smoothed votes if it has at least ``min_votes``, else ``none``.  This is the league's
hand-labelling practice with the labeller replaced by ground truth.

A labelled-frames file is an ``.npz`` with ``yuv`` (N, H, W, 3) uint8, ``labels`` (N, H, W)
uint8 and ``classes`` (the class names the labels index).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .colour_table import CLASSES, DISPLAY_RGB, ColourTable, ColourTableError


def build_table(frames, classes=CLASSES, bits=(6, 6, 6), sigma_cells: float = 1.0,
                min_votes: float = 0.5) -> ColourTable:
    """A :class:`ColourTable` from an iterable of (yuv, labels) pairs.  Raises ``ValueError``."""
    from scipy.ndimage import gaussian_filter

    classes = tuple(classes)
    nc = len(classes)
    shape = tuple(1 << b for b in bits)
    n_cells = shape[0] * shape[1] * shape[2]
    proto = ColourTable(classes, tuple(DISPLAY_RGB.get(c, (128, 128, 128)) for c in classes),
                        np.zeros(shape, np.uint8))
    votes = np.zeros(n_cells * nc, dtype=np.float64)
    n = 0
    for yuv, labels in frames:
        if labels.shape != yuv.shape[:2] or labels.dtype != np.uint8:
            raise ValueError(f"labels must be uint8 {yuv.shape[:2]}, got {labels.dtype} {labels.shape}")
        if int(labels.max(initial=0)) >= nc:
            raise ValueError(f"label {int(labels.max())} beyond the {nc} classes {classes}")
        idx = proto.cell_index(yuv).ravel().astype(np.int64) * nc + labels.ravel()
        votes += np.bincount(idx, minlength=n_cells * nc)
        n += 1
    if n == 0:
        raise ValueError("no labelled frames to calibrate from")
    v = votes.reshape(*shape, nc)
    sm = np.stack([gaussian_filter(v[..., k], sigma_cells, mode="constant") for k in range(nc)], axis=-1)
    table = np.argmax(sm, axis=-1).astype(np.uint8)
    table[sm.max(axis=-1) < min_votes] = 0
    return ColourTable(classes, proto.display_rgb, table)


def load_labelled(path: str | Path):
    """Yield (yuv, labels) pairs from a labelled-frames ``.npz``, relabelled to :data:`CLASSES`."""
    try:
        with np.load(path) as z:
            yuv, labels, names = z["yuv"], z["labels"], [str(c) for c in z["classes"]]
    except (OSError, KeyError, ValueError) as e:
        raise ColourTableError(f"cannot read labelled frames {str(path)!r}: {e}") from e
    missing = [c for c in names if c not in CLASSES]
    if missing:
        raise ColourTableError(f"{path}: unknown classes {missing}; known: {', '.join(CLASSES)}")
    remap = np.array([CLASSES.index(c) for c in names], dtype=np.uint8)
    for y, lab in zip(yuv, labels):
        yield y, remap[lab]
