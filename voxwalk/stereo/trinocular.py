"""Trinocular matching: the top camera (above the left one) adds a vertical pair.

For the depth hypothesis of horizontal disparity d the top image shows the point
``d_v = d * Bv / B`` rows *lower*; ``d_v`` is generally fractional, so the top image is
interpolated linearly between rows (weights quantised to 1/16, which keeps every cost an exact
integer). The two pairs' SAD are summed per hypothesis::

    S(x, y, d) = 16 * S_h(x, y, d) + S_v16(x, y, d_v)      (S_v16: SAD against 16 x the interpolated top)

(``32 * S_h`` where the top pixel falls below the top image), so edges parallel to the horizontal epipolar lines, invisible to the horizontal pair, still give
a sharp minimum through the vertical pair. Costs are computed one hypothesis at a time with a
running winner-take-all (memory: a few images); the filters are shared with the binocular
matcher, the minimum-SAD threshold scaled to two windows and the factor 16 (:data:`SCALE`).
"""

import numpy as np

from . import reference as ref

SCALE = 16


def vertical_shift(dmin: int, nd: int, ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """(whole rows, sixteenths) of the top camera's vertical disparity for each hypothesis."""
    dv16 = np.rint((dmin + np.arange(nd)) * float(ratio) * SCALE).astype(np.int64)
    return dv16 // SCALE, dv16 % SCALE


def vertical_rows(dmin: int, nd: int, ratio: float) -> np.ndarray:
    """Vertical disparity [rows, rounded] of the top camera for each horizontal disparity hypothesis."""
    return np.rint((dmin + np.arange(nd)) * float(ratio)).astype(np.int64)


def _box(img: np.ndarray, w: int) -> np.ndarray:
    import cv2

    n = 2 * w + 1
    s = cv2.boxFilter(img.astype(np.float64), cv2.CV_64F, (n, n), normalize=False, anchor=(w, w),
                      borderType=cv2.BORDER_CONSTANT)
    return s[w:-w, w:-w]


def streaming_wta(cost, nd: int, shape: tuple[int, int]) -> dict:
    """WTA over hypotheses k = 0..nd-1 where ``cost(k)`` gives an (H, W) int64 image (``BIG`` = invalid).

    Same output and tie rule as :func:`reference.wta`, without holding the volume.
    """
    best_s = np.full(shape, ref.BIG, dtype=np.int64)
    best_k = np.full(shape, -1, dtype=np.int64)
    sm1 = np.full(shape, -1, dtype=np.int64)
    sp1 = np.full(shape, -1, dtype=np.int64)
    kmax = np.full(shape, -1, dtype=np.int64)
    prev = None
    for k in range(nd):
        s = cost(k)
        valid = s < ref.BIG
        kmax[valid] = k
        nxt = valid & (best_k == k - 1) & (best_k >= 0)
        sp1[nxt] = s[nxt]
        better = valid & (s < best_s)
        best_s[better] = s[better]
        best_k[better] = k
        sm1[better] = prev[better] if prev is not None else -1
        sp1[better] = -1
        prev = s
    s0 = np.where(best_k >= 0, best_s, -1)
    return {"k": best_k, "s0": s0, "s_m1": sm1, "s_p1": sp1, "kmax": kmax}


def _padded(left, right, top, w, dmax, dv_max):
    lp = np.pad(left, w, mode="edge").astype(np.int64)
    rp = np.pad(right, ((w, w), (w + dmax, w)), mode="edge").astype(np.int64)
    tp = np.pad(top, ((w, w + dv_max + 1), (w, w)), mode="edge").astype(np.int64)
    return lp, rp, tp


def trinocular_costs(left, right, top, w: int, dmin: int, nd: int, ratio: float) -> dict:
    """k, s0, s_m1, s_p1, kmax of the summed costs (see the module doc; costs in 1/16 grey levels).

    ``ratio`` = Bv / B (top offset over the horizontal baseline). A hypothesis is valid where the
    right pixel is inside the image (d <= x); where the top pixel is not (y + d_v > H - 1) the
    horizontal cost counts twice instead.
    """
    import cv2

    ref.check_pair(left, right)
    ref.check_pair(left, top, ("left", "top"))
    H, W = left.shape
    rows, frac = vertical_shift(dmin, nd, ratio)
    dmax = dmin + nd - 1
    dv_max = int(rows.max(initial=0))
    lp = np.pad(left, w, mode="edge")
    rp = np.pad(right, ((w, w), (w + dmax, w)), mode="edge")
    tp = np.pad(top, ((w, w + dv_max + 1), (w, w)), mode="edge").astype(np.int16)
    l16 = lp.astype(np.int16) * SCALE
    n = 2 * w + 1
    # box sums in float32 are exact below 2^24; larger windows use float64
    depth = cv2.CV_32F if n * n * 2 * SCALE * 255 < (1 << 24) else cv2.CV_64F
    ftype = np.float32 if depth == cv2.CV_32F else np.float64
    xs = np.arange(W)[None, :]
    ys = np.arange(H)[:, None]

    def box(img):
        return cv2.boxFilter(img.astype(ftype), depth, (n, n), normalize=False, anchor=(w, w),
                             borderType=cv2.BORDER_CONSTANT)[w:-w, w:-w]

    def cost(k: int) -> np.ndarray:
        d = dmin + k
        r0, a = int(rows[k]), int(frac[k])
        sh = box(cv2.absdiff(lp, rp[:, dmax - d: dmax - d + W + 2 * w]))
        t16 = (SCALE - a) * tp[r0: r0 + H + 2 * w, :] + a * tp[r0 + 1: r0 + 1 + H + 2 * w, :]
        sv = box(cv2.absdiff(l16, t16))
        top_in = ys * SCALE + rows[k] * SCALE + frac[k] <= (H - 1) * SCALE
        s = np.where(top_in, SCALE * sh + sv, 2 * SCALE * sh)
        return np.where(xs >= d, np.rint(s).astype(np.int64), ref.BIG)

    return streaming_wta(cost, nd, (H, W))


def trinocular_reference(left, right, top, w: int, dmin: int, nd: int, ratio: float) -> dict:
    """Plain reference: the full int64 cost volume with exact cumulative-sum box sums, then :func:`reference.wta`."""
    H, W = left.shape
    rows, frac = vertical_shift(dmin, nd, ratio)
    dmax = dmin + nd - 1
    lp, rp, tp = _padded(left, right, top, w, dmax, int(rows.max(initial=0)))
    vol = np.empty((nd, H, W), dtype=np.int64)
    for k in range(nd):
        d = dmin + k
        r0, a = int(rows[k]), int(frac[k])
        t16 = (SCALE - a) * tp[r0: r0 + H + 2 * w, :] + a * tp[r0 + 1: r0 + 1 + H + 2 * w, :]
        ad = SCALE * np.abs(lp - rp[:, dmax - d: dmax - d + W + 2 * w]) + np.abs(SCALE * lp - t16)
        vol[k] = ref.box_sum(ad, w)
        out = np.arange(H) * SCALE + rows[k] * SCALE + frac[k] > (H - 1) * SCALE
        vol[k][out, :] = ref.box_sum(2 * SCALE * np.abs(lp - rp[:, dmax - d: dmax - d + W + 2 * w]), w)[out, :]
        vol[k][:, np.arange(W) < d] = ref.BIG
    return ref.wta(vol, dmin)
