"""The colour regions of :func:`vision.segment.segment`, compiled: label and measure one colour's
box of a class image in one call.

Each colour present costs OpenCV's ``connectedComponentsWithStats`` over its bounding box:
~10-25 us a call whatever the box's size (its outputs, its label image, its thread pool), for a
box of ~1,300 pixels and one or two regions in the acquisition trial.  (The colour's count and
box stay OpenCV's SIMD passes over the whole image, which a compiled scan does not beat.)  Here
a union-find labelling of the box with 8-connectivity gives the same regions, the same numbers:

* the same components (8-connected foreground of the colour inside its bounding box);
* in OpenCV's label order, which its default 8-connected algorithm (a 2 x 2 block scan: BBDT,
  Spaghetti) makes the order of each component's first 2 x 2 block in block-raster order from
  the box's corner -- not the order of its first pixel (the two differ in ~70 % of random masks);
  the regions are then ranked by area, largest first, ties in that label order (numpy's stable
  sort), as the OpenCV path ranks them;
* areas, boxes and centroids as OpenCV computes them: integer sums, the centroid their double
  quotient by the area, plus the box offset and half a pixel as :func:`vision.segment.segment`
  adds them.

OpenCV's labelling stays beside it as its twin (:func:`vision.segment.segment_by_opencv`), for
``ERS7_COMPILED=0``; ``tests/twins.py`` holds the regions equal to the OpenCV path's on random
masks and on class images of rendered frames.
"""

from __future__ import annotations

import numpy as np

from ers7.compiled import jit, warm_once

#: a row of :func:`regions`' output: area, box (u0, v0, u1, v1), centroid (u, v)
AREA, U0, V0, U1, V1, CU, CV = range(7)


@jit
def _find(parent, a):
    root = a
    while parent[root] != root:
        root = parent[root]
    while parent[a] != root:  # path compression
        nxt = parent[a]
        parent[a] = root
        a = nxt
    return root


@jit
def _union(parent, a, b):
    """Join the sets of a and b under the smaller root; returns that root."""
    ra, rb = _find(parent, a), _find(parent, b)
    if ra < rb:
        parent[rb] = ra
        return ra
    parent[ra] = rb
    return rb


@jit
def regions(cls, colour, umin, vmin, bw, bh, min_area, max_regions, out):
    """The regions of ``colour`` in the box ``[umin, umin + bw) x [vmin, vmin + bh)`` of the class
    image ``cls`` (the colour's bounding box), largest first: at most ``max_regions`` rows of
    ``out`` (see ``AREA``..``CV``), none of fewer than ``min_area`` pixels; returns how many."""
    lab = np.zeros(bw * bh, dtype=np.int32)
    parent = np.empty(bw * bh + 1, dtype=np.int32)
    n_labels = 0
    for v in range(bh):
        for u in range(bw):
            if cls[vmin + v, umin + u] != colour:
                continue
            # the scanned neighbours: a labelled north pixel touches all the others, a west one
            # touches north-west; only two of them can belong to different sets (the classic
            # decision tree, so most pixels copy a label without a find)
            i = v * bw + u
            n_ = lab[i - bw] if v > 0 else 0
            w_ = lab[i - 1] if u > 0 else 0
            nw = lab[i - bw - 1] if v > 0 and u > 0 else 0
            ne = lab[i - bw + 1] if v > 0 and u + 1 < bw else 0
            best = 0
            if n_:
                best = n_
            elif w_:
                best = _union(parent, w_, ne) if ne else w_
            elif nw:
                best = _union(parent, nw, ne) if ne else nw
            elif ne:
                best = ne
            if best == 0:
                n_labels += 1
                parent[n_labels] = n_labels
                best = n_labels
            lab[v * bw + u] = best
    # per component (its root): area, box, coordinate sums, first 2 x 2 block
    area = np.zeros(n_labels + 1, dtype=np.int64)
    box = np.empty((n_labels + 1, 4), dtype=np.int64)
    sums = np.zeros((n_labels + 1, 2), dtype=np.int64)
    block = np.empty(n_labels + 1, dtype=np.int64)
    blocks_per_row = bw // 2 + 1
    for p in range(1, n_labels + 1):  # each provisional label's root, once
        parent[p] = _find(parent, p)
    for v in range(bh):
        for u in range(bw):
            p = lab[v * bw + u]
            if not p:
                continue
            r = parent[p]
            b = (v // 2) * blocks_per_row + u // 2
            if area[r] == 0:
                box[r, 0], box[r, 1], box[r, 2], box[r, 3] = u, v, u, v
                block[r] = b
            else:
                box[r, 0], box[r, 2] = min(box[r, 0], u), max(box[r, 2], u)
                box[r, 3] = v
                if b < block[r]:
                    block[r] = b
            area[r] += 1
            sums[r, 0] += u
            sums[r, 1] += v
    roots = np.empty(n_labels, dtype=np.int64)
    k = 0
    for r in range(1, n_labels + 1):
        if area[r]:
            roots[k] = r
            k += 1
    # OpenCV's label order (first block), then largest first with ties in that order: two
    # insertion sorts, both stable (a frame's colour has a handful of regions)
    for i in range(1, k):
        r = roots[i]
        j = i - 1
        while j >= 0 and block[roots[j]] > block[r]:
            roots[j + 1] = roots[j]
            j -= 1
        roots[j + 1] = r
    for i in range(1, k):
        r = roots[i]
        j = i - 1
        while j >= 0 and area[roots[j]] < area[r]:
            roots[j + 1] = roots[j]
            j -= 1
        roots[j + 1] = r
    n = 0
    for i in range(min(k, max_regions)):
        r = roots[i]
        if area[r] < min_area:
            break
        out[n, AREA] = area[r]
        out[n, U0], out[n, V0] = box[r, 0] + umin, box[r, 1] + vmin
        out[n, U1], out[n, V1] = box[r, 2] + umin, box[r, 3] + vmin
        out[n, CU] = (sums[r, 0] / area[r] + umin) + 0.5
        out[n, CV] = (sums[r, 1] / area[r] + vmin) + 0.5
        n += 1
    return n


@warm_once(regions)
def warm() -> dict:
    """Compile (or load) the kernel with perception's argument types, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call (see :func:`fieldsim.body_kernel.warm`)."""
    img = np.zeros((4, 4), np.uint8)
    img[1:3, 1:3] = 6
    regions(img, 6, 1, 1, 2, 2, 4, 16, np.zeros((16, 7)))
