"""Trinocular matching: the top camera (above the left one) adds a vertical pair.

For the depth hypothesis of horizontal disparity d the top image shows the point d * Bv / B
rows lower (rounded to the nearest row), so the two pairs' SAD are summed per hypothesis:
``S(x, y, d) = S_h(x, y, d) + S_v(x, y, round(d Bv / B))``. Edges parallel to the horizontal
epipolar lines, invisible to the horizontal pair, then give a clear minimum through the
vertical pair. The costs are exact integer box sums (OpenCV's box filter on float32 holds them
exactly, they stay below 2^24) computed one hypothesis at a time with a running
winner-take-all, so memory stays at a few images; the filters are shared with the binocular
matcher (the minimum-SAD threshold counts two windows).
"""

import numpy as np

from . import reference as ref


def vertical_rows(dmin: int, nd: int, ratio: float) -> np.ndarray:
    """Vertical disparity [rows] of the top camera for each horizontal disparity hypothesis."""
    return np.rint((dmin + np.arange(nd)) * float(ratio)).astype(np.int64)


def _box(img: np.ndarray, w: int) -> np.ndarray:
    import cv2

    n = 2 * w + 1
    s = cv2.boxFilter(img.astype(np.float32), cv2.CV_32F, (n, n), normalize=False, anchor=(w, w),
                      borderType=cv2.BORDER_CONSTANT)
    return s[w:-w, w:-w]


def streaming_wta(cost, nd: int, shape: tuple[int, int]) -> dict:
    """WTA over hypotheses k = 0..nd-1 where ``cost(k)`` gives an (H, W) int64 image (``BIG`` = invalid).

    Same output and tie rule as :func:`reference.wta`, without holding the volume.
    """
    H, W = shape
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


def trinocular_costs(left, right, top, w: int, dmin: int, nd: int, ratio: float) -> dict:
    """k, s0, s_m1, s_p1, kmax of the summed horizontal + vertical SAD (see the module doc).

    ``ratio`` = Bv / B (top offset over the horizontal baseline). A hypothesis is valid where the
    right pixel is inside the image (d <= x) and the top pixel too (y + d_v <= H - 1).
    """
    ref.check_pair(left, right)
    ref.check_pair(left, top, ("left", "top"))
    H, W = left.shape
    dv = vertical_rows(dmin, nd, ratio)
    dmax = dmin + nd - 1
    lp = np.pad(left, w, mode="edge").astype(np.int16)
    rp = np.pad(right, ((w, w), (w + dmax, w)), mode="edge").astype(np.int16)
    tp = np.pad(top, ((w, w + int(dv.max(initial=0))), (w, w)), mode="edge").astype(np.int16)
    xs = np.arange(W)[None, :]
    ys = np.arange(H)[:, None]

    def cost(k: int) -> np.ndarray:
        d = dmin + k
        sh = _box(np.abs(lp - rp[:, dmax - d: dmax - d + W + 2 * w]), w)
        sv = _box(np.abs(lp - tp[dv[k]: dv[k] + H + 2 * w, :]), w)
        s = np.rint(sh + sv).astype(np.int64)
        return np.where((xs >= d) & (ys + dv[k] <= H - 1), s, ref.BIG)

    return streaming_wta(cost, nd, (H, W))


def trinocular_reference(left, right, top, w: int, dmin: int, nd: int, ratio: float) -> dict:
    """Plain reference: full int64 volumes of both pairs, summed, then :func:`reference.wta`."""
    vol = ref.sad_volume(left, right, w, dmin, nd)
    vv = ref.sad_volume_vertical(left, top, w, vertical_rows(dmin, nd, ratio))
    bad = (vol >= ref.BIG) | (vv >= ref.BIG)
    return ref.wta(np.where(bad, ref.BIG, vol + vv), dmin)
