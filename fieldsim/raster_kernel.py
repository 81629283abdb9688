"""The head camera's exact ray casts and projections, compiled: :class:`fieldsim.raster.Rasteriser`'s
beacons, goal mouths and ball (one call each over the pixels of their image boxes), its image
boxes and its wall polygons.

The numpy twin casts these rays as numpy expressions over a box's pixels (~20
array operations of a few hundred to a few thousand float32 values, each paying numpy's
per-call cost) and projects the boxes' and walls' corners with a few small products; here one
loop visits each pixel or corner once.  Bit for bit the numpy arithmetic it replaces, pixel by
pixel (issue 10: compiled kernels leave reports unchanged):

* every value is float32 where numpy's is: numpy 2 casts a Python float meeting a float32 array
  to float32 first, in arithmetic and in comparisons alike (NEP 50), so the callers pass those
  scalars already cast, and each expression keeps numpy's operation order;
* ``+``, ``-``, ``*``, ``/`` and ``sqrt`` are IEEE operations either way; without ``fastmath``
  LLVM neither reassociates nor fuses a multiply and an add, and division by zero gives
  infinities and NaNs as numpy's does (``ieee_division``);
* ``np.where(c, x, inf)`` computes ``x`` everywhere and keeps it where ``c``: the same as
  computing it only there; ``np.minimum`` keeps the first operand when it is smaller or NaN;
* the small products ``(p - c) @ R`` are summed in the fixed order the numpy twin uses too
  (``fieldsim.raster._to_camera``), not by a BLAS kernel; ``np.rint`` rounds half to even, as
  Python's ``round`` does.

The numpy expressions stay beside the kernels as their twin, for ``ERS7_COMPILED=0`` (these
loops run as Python take ~7 times numpy's: 1.9 against 0.26 ms a frame's object ids);
``tests/twins.py`` holds whole object-id images equal, kernels against numpy, over random camera
poses, balls at walls and in goals, and cameras in the goal mouths.  Compiled once a machine and
cached beside this file, like :mod:`fieldsim.body_kernel`.
"""

from __future__ import annotations

import math

import numpy as np

from ers7.compiled import jit, warm_once  # numba's settings for every kernel (SVML off, cached, no fastmath)

# object ids (fieldsim.raster's: that module imports this one, so they are repeated here, and a
# test holds them equal)
BACKGROUND, CARPET, GOAL_YELLOW, GOAL_SKY_BLUE, BALL = 0, 1, 4, 5, 6

_TINY = np.float32(1e-9)  # the numpy twin's 1e-9 against float32 rays: cast to float32
_INF = np.float32(np.inf)


@jit
def field_ray(R, a, b):
    """Field-frame direction (float32) of the camera ray (1, a, b): ``Rasteriser._rays``'s
    ``R[i, 0] + R[i, 1] a + R[i, 2] b``, in its order."""
    return ((R[0, 0] + R[0, 1] * a) + R[0, 2] * b, (R[1, 0] + R[1, 1] * a) + R[1, 2] * b,
            (R[2, 0] + R[2, 1] * a) + R[2, 2] * b)


@jit(ieee_division=True)
def beacon(ids, v0, v1, u0, u1, ray_a, ray_b, R, ox, oy, cq, cz, z_lo, z_band1, z_band2, z_top,
           base, coloured):
    """Draw a beacon's pixels of box ``[v0, v1) x [u0, u1)`` into ``ids``: the ray-cylinder
    test of ``Rasteriser._beacon``.  ``R`` float32 rotation, ``ox, oy`` camera minus axis (mm),
    ``cq`` = ox^2 + oy^2 - r^2, ``cz`` camera height, the band edges (mm): all float32.
    ``coloured`` (box-sized uint8) is set 1 where a coloured band was drawn."""
    for v in range(v0, v1):
        b = ray_b[v]
        for u in range(u0, u1):
            dx, dy, dz = field_ray(R, ray_a[u], b)
            aq = dx * dx + dy * dy
            bq = ox * dx + oy * dy
            disc = bq * bq - aq * cq
            hit = disc >= 0
            t = (-bq - np.sqrt(disc if hit else np.float32(0.0))) / aq
            z = cz + t * dz
            hit = hit and t > 0 and z >= z_lo and z <= z_top
            band = base
            if z >= z_band1:
                band = base + 1
            if z >= z_band2:
                band = base + 2
            if hit:
                ids[v, u] = band
            coloured[v - v0, u - u0] = hit and band > base


@jit(ieee_division=True)
def mouth(ids, v0, v1, u0, u1, ray_a, ray_b, R, sx, end_x, cx, cy, cz, half_goal_w, wall_h,
          back_x, goal_w, goal_h):
    """Pixels of a goal mouth's box whose rays go through the mouth: what they meet in the goal
    box (``Rasteriser._mouth`` and ``_goal``).  All float32: ``sx`` +1 at the yellow goal's end,
    -1 at the other; ``end_x`` = sx half_length - camera x, computed in float64 as the
    numpy twin does; ``back_x`` = sx (half_length + goal_depth) as a float32 product;
    ``cx, cy, cz`` the camera (mm)."""
    gid = GOAL_YELLOW if sx > 0 else GOAL_SKY_BLUE
    for v in range(v0, v1):
        b = ray_b[v]
        for u in range(u0, u1):
            dx, dy, dz = field_ray(R, ray_a[u], b)
            t = end_x / dx if sx * dx > _TINY else _INF
            y = cy + t * dy
            z = cz + t * dz
            if not (abs(y) < half_goal_w and z >= 0 and z < wall_h):
                continue
            t_back = (back_x - cx) / dx if abs(dx) > _TINY else _INF
            sign = np.float32(1.0) if dy > 0 else (np.float32(-1.0) if dy < 0 else dy)
            t_side = (sign * goal_w / np.float32(2.0) - cy) / dy if abs(dy) > _TINY else _INF
            t_floor = -cz / dz if dz < -_TINY else _INF
            t2 = t_back if (t_back < t_side or math.isnan(t_back)) else t_side
            z2 = cz + t2 * dz
            if t_floor < t2:
                ids[v, u] = CARPET
            elif z2 < goal_h:
                ids[v, u] = gid
            else:
                ids[v, u] = BACKGROUND


@jit(ieee_division=True)
def ball(ids, v0, v1, u0, u1, ray_a, ray_b, len2, ox, oy, oz, cq, draw, hit_out, t_out, shade, band_out):
    """The ray-sphere test of ``Rasteriser._ball`` over box ``[v0, v1) x [u0, u1)``, in camera
    axes: ``ox, oy, oz`` camera minus ball centre, ``cq`` = |o|^2 - r^2, ``len2`` the squared
    ray lengths (all float32).  Fills ``hit_out`` (uint8), ``t_out`` (float32) and ``band_out``
    (uint8: each hit pixel's shading band id, :func:`ball_band`), box-sized; with ``draw``,
    writes the bands into ``ids`` where the ball is hit.  ``shade`` (float32): the light and
    half vectors in camera axes, 1/r, the highlight's cosine and the band thresholds
    (``Rasteriser._ball_shade``).  Returns the pixels hit."""
    n = 0
    for v in range(v0, v1):
        b = ray_b[v]
        for u in range(u0, u1):
            aq = len2[v, u]
            bq = (ox + oz * b) + oy * ray_a[u]
            disc = bq * bq - aq * cq
            hit = disc >= 0
            t = (-bq - np.sqrt(disc if hit else np.float32(0.0))) / aq
            hit = hit and t > 0
            hit_out[v - v0, u - u0] = hit
            t_out[v - v0, u - u0] = t
            if hit:
                n += 1
                band = ball_band(ox + t, oy + t * ray_a[u], oz + t * b, shade)
                band_out[v - v0, u - u0] = band
                if draw:
                    ids[v, u] = band
    return n


@jit
def ball_band(px, py, pz, shade):
    """The shading band of the ball's surface point (px, py, pz) (camera axes, from its centre,
    float32): the highlight where the normal is within the spot of the half vector, else by the
    normal's cosine with the light.  ``shade`` = (Lx, Ly, Lz, Hx, Hy, Hz, 1/r, cos spot,
    thresholds of the top, upper-side and lower-side bands, ids of highlight, top, upper side,
    lower side, underside)."""
    nh = ((px * shade[3] + py * shade[4]) + pz * shade[5]) * shade[6]
    if nh >= shade[7]:
        return np.uint8(shade[11])
    nl = ((px * shade[0] + py * shade[1]) + pz * shade[2]) * shade[6]
    if nl >= shade[8]:
        return np.uint8(shade[12])
    if nl >= shade[9]:
        return np.uint8(shade[13])
    if nl >= shade[10]:
        return np.uint8(shade[14])
    return np.uint8(shade[15])


@jit(ieee_division=True)
def to_camera(points, c, R, out):
    """Camera-frame coordinates ``(p - c) @ R`` of each row of ``points`` into ``out``, in a
    fixed order (x R[0] + y R[1]) + z R[2], the same on every CPU (numpy's ``@`` goes to the BLAS
    kernel the CPU selects)."""
    for m in range(points.shape[0]):
        d0, d1, d2 = points[m, 0] - c[0], points[m, 1] - c[1], points[m, 2] - c[2]
        for j in range(3):
            out[m, j] = (d0 * R[0, j] + d1 * R[1, j]) + d2 * R[2, j]


@jit(ieee_division=True)
def boxes(centres, radii, corners, edge_i, edge_j, c, R, sh, ch, sv, cv, near, cx, cy, fx, fy, W, H,
          out, inside):
    """Image boxes of cuboids (``Rasteriser._boxes``): per cuboid k with bounding sphere
    (``centres[k]``, ``radii[k]``) and 8 ``corners[k]``, ``out[k]`` = (v0, v1, u0, u1) clipped
    to the image, or all -1 when culled or off it, and ``inside[k]`` whether it lies wholly in
    the image.  ``edge_i, edge_j`` are a cuboid's 12 edges, by corner index."""
    n = centres.shape[0]
    loc = np.empty((n, 3))
    to_camera(centres, c, R, loc)
    p = np.empty((8, 3))
    q = np.empty((20, 3))
    for k in range(n):
        out[k, 0] = out[k, 1] = out[k, 2] = out[k, 3] = -1
        inside[k] = False
        x, y, z = loc[k, 0], loc[k, 1], loc[k, 2]
        rho = radii[k]
        if not (x > near - rho and abs(y) * ch - x * sh < rho and abs(z) * cv - x * sv < rho):
            continue
        to_camera(corners[k], c, R, p)
        n_front = 0
        for m in range(8):
            if p[m, 0] >= near:
                q[n_front, 0], q[n_front, 1], q[n_front, 2] = p[m, 0], p[m, 1], p[m, 2]
                n_front += 1
        if n_front == 0:
            continue
        whole = n_front == 8
        nq = n_front
        if not whole:  # where the edges cross the near plane
            for e in range(edge_i.size):
                i, j = edge_i[e], edge_j[e]
                if (p[i, 0] >= near) != (p[j, 0] >= near):
                    f = (near - p[i, 0]) / (p[j, 0] - p[i, 0])
                    for a in range(3):
                        q[nq, a] = p[i, a] + f * (p[j, a] - p[i, a])
                    nq += 1
        umin = vmin = np.inf
        umax = vmax = -np.inf
        for m in range(nq):
            uu = cx - fx * q[m, 1] / q[m, 0]
            vv = cy - fy * q[m, 2] / q[m, 0]
            umin, umax = min(umin, uu), max(umax, uu)
            vmin, vmax = min(vmin, vv), max(vmax, vv)
        u0, u1 = max(0, math.floor(max(umin, -1.0))), min(W, math.ceil(min(umax, W + 1.0)) + 1)
        v0, v1 = max(0, math.floor(max(vmin, -1.0))), min(H, math.ceil(min(vmax, H + 1.0)) + 1)
        if u0 < u1 and v0 < v1:
            out[k, 0], out[k, 1], out[k, 2], out[k, 3] = v0, v1, u0, u1
        inside[k] = whole and umin >= -1 and umax <= W + 1 and vmin >= -1 and vmax <= H + 1


@jit(ieee_division=True)
def wall_polygons(wall_pts, c, R, sh, ch, sv, cv, near, ox, oy, fx, fy, poly, n_vertices):
    """The wall quads' image polygons (``Rasteriser._walls``): per wall i (corners
    ``wall_pts[4 i:4 i + 4]``), ``n_vertices[i]`` = 0 when all its corners lie beyond one side
    of the view (or behind the camera plane), else its corners clipped at depth ``near`` and
    projected to image points with 4 fractional bits (``poly[i, :n]``, rounded half to even
    like Python's ``round``)."""
    loc = np.empty((wall_pts.shape[0], 3))
    to_camera(wall_pts, c, R, loc)
    quad = np.empty((5, 3))
    for i in range(8):
        n_vertices[i] = 0
        beyond = False
        for plane in range(5):
            out = 0
            for m in range(4 * i, 4 * i + 4):
                x, y, z = loc[m, 0], loc[m, 1], loc[m, 2]
                if plane == 0:
                    d = (-sh * x + ch * y) + 0.0 * z
                elif plane == 1:
                    d = (-sh * x + -ch * y) + 0.0 * z
                elif plane == 2:
                    d = (-sv * x + 0.0 * y) + cv * z
                elif plane == 3:
                    d = (-sv * x + 0.0 * y) + -cv * z
                else:
                    d = (-1.0 * x + 0.0 * y) + 0.0 * z
                out += d > (-near if plane == 4 else 0.0)
            beyond = beyond or out == 4
        if beyond:
            continue
        # clip at the camera plane (fieldsim.raster._clip_near)
        n = 0
        for e in range(4):
            a, b = 4 * i + e, 4 * i + (e + 1) % 4
            ina, inb = loc[a, 0] >= near, loc[b, 0] >= near
            if ina:
                quad[n, 0], quad[n, 1], quad[n, 2] = loc[a, 0], loc[a, 1], loc[a, 2]
                n += 1
            if ina != inb:
                f = (near - loc[a, 0]) / (loc[b, 0] - loc[a, 0])
                quad[n, 0] = near
                quad[n, 1] = loc[a, 1] + f * (loc[b, 1] - loc[a, 1])
                quad[n, 2] = loc[a, 2] + f * (loc[b, 2] - loc[a, 2])
                n += 1
        for m in range(n):
            d, y, z = quad[m, 0], quad[m, 1], quad[m, 2]
            poly[i, m, 0] = np.rint((ox - fx * y / d) * 16.0)
            poly[i, m, 1] = np.rint((oy - fy * z / d) * 16.0)
        n_vertices[i] = n


# --- OpenCV's convex fill, without its walk through the rows above the image --------------------
#
# ``cv2.fillConvexPoly`` (``FillConvexPoly`` in OpenCV's imgproc/src/drawing.cpp) draws the
# polygon's outline with ``Line2`` (16.16 fixed point, clipped to the image) and then walks its
# two edges one row at a time from the top vertex, drawing only the rows inside the image.  A
# wall quad clipped at the camera's 1 mm near plane can have a vertex 10^5-10^6 rows above the
# image, and that walk then costs up to ~1 ms for a fill whose visible part costs ~3 us (RESULTS.md,
# 2026-12-21, third session).  The functions below are the same integer arithmetic -- the outline,
# the clipping (whose intercepts OpenCV computes in double and truncates, as here), the edge walk
# and its C division that truncates toward zero -- except that the rows above the image, which
# draw nothing, are crossed in one step (the walk is ``x += dx`` a row, so k rows are
# ``x += k dx`` exactly).  ``fieldsim.raster`` checks them against the installed OpenCV once a
# process and keeps OpenCV's fill if any pixel differs.

_XY_SHIFT = 16
_XY_ONE = 1 << _XY_SHIFT


@jit
def _c_div(a, b):
    """C's integer division (truncates toward zero; Python's ``//`` floors)."""
    q = abs(a) // abs(b)
    return -q if (a < 0) != (b < 0) else q


@jit
def _clip_line(width, height, x1, y1, x2, y2):
    """OpenCV's ``clipLine(Size2l, ...)``: (whether any of it is inside, the clipped ends)."""
    right, bottom = width - 1, height - 1
    c1 = (x1 < 0) + (x1 > right) * 2 + (y1 < 0) * 4 + (y1 > bottom) * 8
    c2 = (x2 < 0) + (x2 > right) * 2 + (y2 < 0) * 4 + (y2 > bottom) * 8
    if (c1 & c2) == 0 and (c1 | c2) != 0:
        if c1 & 12:  # the second end's cut below uses this one's new place, as OpenCV's does
            a = 0 if c1 < 8 else bottom
            x1 += np.int64(float(a - y1) * float(x2 - x1) / float(y2 - y1))
            y1 = a
            c1 = (x1 < 0) + (x1 > right) * 2
        if c2 & 12:
            a = 0 if c2 < 8 else bottom
            x2 += np.int64(float(a - y2) * float(x2 - x1) / float(y2 - y1))
            y2 = a
            c2 = (x2 < 0) + (x2 > right) * 2
        if (c1 & c2) == 0 and (c1 | c2) != 0:
            if c1:
                a = 0 if c1 == 1 else right
                y1 += np.int64(float(a - x1) * float(y2 - y1) / float(x2 - x1))
                x1 = a
                c1 = 0
            if c2:
                a = 0 if c2 == 1 else right
                y2 += np.int64(float(a - x2) * float(y2 - y1) / float(x2 - x1))
                x2 = a
                c2 = 0
    return (c1 | c2) == 0, x1, y1, x2, y2


@jit
def _put(img, x, y, colour):
    if 0 <= x < img.shape[1] and 0 <= y < img.shape[0]:
        img[y, x] = colour


@jit
def _line2(img, x1, y1, x2, y2, colour):
    """OpenCV's ``Line2``: an 8-connected line between 16.16 fixed-point ends."""
    h, w = img.shape
    ok, x1, y1, x2, y2 = _clip_line(np.int64(w) << _XY_SHIFT, np.int64(h) << _XY_SHIFT, x1, y1, x2, y2)
    if not ok:
        return
    dx, dy = x2 - x1, y2 - y1
    ax, ay = abs(dx), abs(dy)
    if ax > ay:  # step along x, from the left end
        if dx < 0:
            dy = -dy
            x1, x2, y1, y2 = x2, x1, y2, y1
        x_step, y_step = np.int64(_XY_ONE), _c_div(dy << _XY_SHIFT, ax | 1)
        count = (x2 - x1) >> _XY_SHIFT
    else:  # step along y, from the upper end
        if dy < 0:
            dx = -dx
            x1, x2, y1, y2 = x2, x1, y2, y1
        x_step, y_step = _c_div(dx << _XY_SHIFT, ay | 1), np.int64(_XY_ONE)
        count = (y2 - y1) >> _XY_SHIFT
    half = _XY_ONE >> 1
    x1 += half
    y1 += half
    _put(img, (x2 + half) >> _XY_SHIFT, (y2 + half) >> _XY_SHIFT, colour)
    if ax > ay:
        x1 >>= _XY_SHIFT
        while count >= 0:
            _put(img, x1, y1 >> _XY_SHIFT, colour)
            x1 += 1
            y1 += y_step
            count -= 1
    else:
        y1 >>= _XY_SHIFT
        while count >= 0:
            _put(img, x1 >> _XY_SHIFT, y1, colour)
            x1 += x_step
            y1 += 1
            count -= 1


@jit
def _scan_rows(img, v, n, colour, shift):
    """``FillConvexPoly``'s edge walk over vertices ``v[:n]`` (image points with ``shift``
    fractional bits), the rows above the image crossed at once."""
    delta = (1 << shift) >> 1
    h, w = img.shape
    imin = 0
    xmin = xmax = np.int64(v[0, 0])
    ymin = ymax = np.int64(v[0, 1])
    for i in range(n):
        px, py = np.int64(v[i, 0]), np.int64(v[i, 1])
        if py < ymin:
            ymin, imin = py, i
        ymax, xmax, xmin = max(ymax, py), max(xmax, px), min(xmin, px)
    xmin, xmax = (xmin + delta) >> shift, (xmax + delta) >> shift
    ymin, ymax = (ymin + delta) >> shift, (ymax + delta) >> shift
    if n < 3 or xmax < 0 or ymax < 0 or xmin >= w or ymin >= h:
        return
    ymax = min(ymax, h - 1)
    edges = n
    # the two edges, walking away from the top vertex in either direction
    e_idx = np.array([imin, imin], np.int64)
    e_di = np.array([1, n - 1], np.int64)
    e_x = np.array([-_XY_ONE, -_XY_ONE], np.int64)
    e_dx = np.zeros(2, np.int64)
    e_ye = np.array([ymin, ymin], np.int64)
    half = _XY_ONE >> 1
    y = ymin
    while True:
        for i in range(2):
            if y >= e_ye[i]:  # this edge ends here: take the next one that goes down
                idx0, di = e_idx[i], e_di[i]
                idx = idx0 + di
                if idx >= n:
                    idx -= n
                while True:
                    more = edges > 0
                    edges -= 1
                    if not more:
                        break
                    ty = (np.int64(v[idx, 1]) + delta) >> shift
                    if ty > y:
                        xs = np.int64(v[idx0, 0]) << (_XY_SHIFT - shift)
                        xe = np.int64(v[idx, 0]) << (_XY_SHIFT - shift)
                        e_ye[i] = ty
                        e_dx[i] = _c_div((xe - xs) * 2 + (ty - y), 2 * (ty - y))
                        e_x[i] = xs
                        e_idx[i] = idx
                        break
                    idx0 = idx
                    idx += di
                    if idx >= n:
                        idx -= n
        if edges < 0:
            break
        if y >= 0:
            left, right = (1, 0) if e_x[0] > e_x[1] else (0, 1)
            x1 = (e_x[left] + half) >> _XY_SHIFT
            x2 = (e_x[right] + half) >> _XY_SHIFT
            if x2 >= 0 and x1 < w:
                for u in range(max(x1, 0), min(x2, w - 1) + 1):
                    img[y, u] = colour
            rows = 1
        else:  # above the image nothing is drawn: on to the next edge's start, or to row 0
            rows = max(min(e_ye[0], e_ye[1], 0) - y, 1)
        e_x[0] += rows * e_dx[0]
        e_x[1] += rows * e_dx[1]
        y += rows
        if y > ymax:
            break


@jit
def fill_convex_poly(img, v, n, colour, shift):
    """``cv2.fillConvexPoly(img, v[:n], colour, cv2.LINE_8, shift)``, pixel for pixel, in time
    that does not grow with how far outside the image the vertices lie (see above)."""
    s = _XY_SHIFT - shift
    px, py = np.int64(v[n - 1, 0]) << s, np.int64(v[n - 1, 1]) << s
    for k in range(n):  # the outline, from the last vertex round
        qx, qy = np.int64(v[k, 0]) << s, np.int64(v[k, 1]) << s
        _line2(img, px, py, qx, qy, colour)
        px, py = qx, qy
    _scan_rows(img, v, n, colour, shift)


@jit
def fill_polygons(img, polys, counts, colour, shift):
    """:func:`fill_convex_poly` of each ``polys[i, :counts[i]]`` with ``counts[i]`` > 0."""
    for i in range(counts.size):
        if counts[i]:
            fill_convex_poly(img, polys[i], counts[i], colour, shift)


# --- the floor's homography and the sky above the horizon ---------------------------------------


@jit(ieee_division=True)
def floor_homography(R, c, k_inv, plan_from_floor, M, horizon):
    """``Rasteriser._floor``'s homography from image points to floor-plan cells into ``M`` (3 x 3),
    and the image's ray-height row (``B[2]``: a point's ray points down where
    ``horizon . (x, y, 1)`` < 0) into ``horizon``: the same products in the same order as its
    plain-float ``_matmul3``s (``k_inv``: image point -> camera ray; ``plan_from_floor``: floor
    point (mm) -> plan cell)."""
    B = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            B[i, j] = (R[i, 0] * k_inv[0, j] + R[i, 1] * k_inv[1, j]) + R[i, 2] * k_inv[2, j]
    Hf = np.empty((3, 3))  # where the ray meets z = 0: (cx Dz - cz Dx, cy Dz - cz Dy, Dz)
    for j in range(3):
        Hf[0, j] = c[0] * B[2, j] - c[2] * B[0, j]
        Hf[1, j] = c[1] * B[2, j] - c[2] * B[1, j]
        Hf[2, j] = B[2, j]
    for i in range(3):
        for j in range(3):
            M[i, j] = (plan_from_floor[i, 0] * Hf[0, j] + plan_from_floor[i, 1] * Hf[1, j]) + plan_from_floor[i, 2] * Hf[2, j]
        horizon[i] = B[2, i]


@jit(ieee_division=True)
def sky_polygon(horizon, W, H, out):
    """The part of the image (a pixel beyond each edge) whose rays point up (``horizon`` from
    :func:`floor_homography`), as image points with 4 fractional bits into ``out`` (8 x 2 int32,
    rounded half to even like Python's ``round``); returns how many (fewer than 3: no sky)."""
    n = 0
    for i in range(4):
        xa = -1.0 if i == 0 or i == 3 else W + 1.0
        ya = -1.0 if i <= 1 else H + 1.0
        xb = -1.0 if i == 2 or i == 3 else W + 1.0  # the next corner, clockwise
        yb = -1.0 if i == 0 or i == 3 else H + 1.0
        za = (horizon[0] * xa + horizon[1] * ya) + horizon[2]
        zb = (horizon[0] * xb + horizon[1] * yb) + horizon[2]
        if za >= -1e-6:
            out[n, 0], out[n, 1] = np.rint(xa * 16.0), np.rint(ya * 16.0)
            n += 1
        if (za >= -1e-6) != (zb >= -1e-6):
            f = (-1e-6 - za) / (zb - za)
            out[n, 0] = np.rint((xa + f * (xb - xa)) * 16.0)
            out[n, 1] = np.rint((ya + f * (yb - ya)) * 16.0)
            n += 1
    return n


# --- the camera's motion blur: its kernel's taps -----------------------------------------------


@jit
def blur_taps(du, dv, half, samples, ker):
    """Add ``fieldsim.camera.CameraRenderer._blur``'s bilinear taps of ``samples`` points along
    the image motion (``du``, ``dv``) px, centred on (``half``, ``half``), into the float32
    ``ker``: as there, each weight is computed in double and added to its float32 tap in float32
    (numpy 2 casts a Python float meeting a float32 scalar to float32 first, NEP 50).  Interpreted,
    these ~4 x 24 float32 scalar updates cost up to ~170 us a blurred frame, more than the blur."""
    for i in range(samples):
        f = i / (samples - 1) - 0.5
        x, y = half + f * du, half + f * dv
        x0, y0 = math.floor(x), math.floor(y)
        ax, ay = x - x0, y - y0
        ker[y0, x0] += np.float32((1 - ax) * (1 - ay))
        ker[y0, x0 + 1] += np.float32(ax * (1 - ay))
        ker[y0 + 1, x0] += np.float32((1 - ax) * ay)
        ker[y0 + 1, x0 + 1] += np.float32(ax * ay)


@warm_once(beacon, mouth, ball, ball_band, boxes, wall_polygons, fill_polygons, floor_homography, sky_polygon,
           fill_convex_poly, blur_taps)
def warm() -> dict:
    """Compile (or load from the cache) and run the kernels, once a process; returns
    ``{"first_call_s", "cached"}`` of that first call (see :func:`fieldsim.body_kernel.warm`)."""
    f32 = np.float32
    ids = np.zeros((2, 2), np.uint8)
    ra = rb = np.zeros(2, np.float32)
    R = np.eye(3, dtype=np.float32)
    box_u8, box_f32 = np.zeros((2, 2), np.uint8), np.zeros((2, 2), np.float32)
    beacon(ids, 0, 2, 0, 2, ra, rb, R, f32(1), f32(1), f32(1), f32(1), f32(0), f32(1), f32(2),
           f32(3), 7, box_u8)
    mouth(ids, 0, 2, 0, 2, ra, rb, R, f32(1), f32(1), f32(0), f32(0), f32(1), f32(1), f32(1),
          f32(1), f32(1), f32(1))
    shade = np.array([0, 0, 1, 0, 0, 1, 1, 0.98, 0.5, 0, -0.5, 10, 6, 7, 8, 9], np.float32)
    ball(ids, 0, 2, 0, 2, ra, rb, np.ones((2, 2), np.float32), f32(1), f32(0), f32(0), f32(1),
         True, box_u8, box_f32, shade, box_u8.copy())
    c, R64 = np.zeros(3), np.eye(3)
    boxes(np.ones((1, 3)), np.ones(1), np.ones((1, 8, 3)), np.zeros(12, np.int64), np.ones(12, np.int64), c,
          R64, 0.5, 0.5, 0.5, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 2, 2, np.zeros((1, 4), np.int64), np.zeros(1, np.uint8))
    wall_polygons(np.ones((32, 3)), c, R64, 0.5, 0.5, 0.5, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0,
                  np.zeros((8, 5, 2), np.int32), np.zeros(8, np.int64))
    fill_polygons(np.zeros((2, 2), np.uint8), np.zeros((8, 5, 2), np.int32), np.zeros(8, np.int64), 3, 4)
    horizon, sky = np.zeros(3), np.zeros((8, 2), np.int32)
    floor_homography(R64, c, R64, R64, np.zeros((3, 3)), horizon)
    sky_polygon(horizon, 2, 2, sky)
    fill_convex_poly(np.zeros((2, 2), np.uint8), sky, 3, 255, 4)
    blur_taps(1.0, 0.5, 2, 3, np.zeros((5, 5), np.float32))
