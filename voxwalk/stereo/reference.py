"""NumPy reference of the paper's correlation stereo (slow and plain; the Taichi kernels must agree).

Definitions used everywhere in :mod:`voxwalk.stereo` (images are (H, W) uint8, row 0 at the top):

* Disparity ``d = dmin + k`` (k = 0 .. nd-1): the left pixel (x, y) matches the right pixel
  (x - d, y). The top camera sits above the left one, so a point at depth Z appears
  ``d_v = d * Bv / B`` rows *lower* in the top image: (x, y + d_v).
* SAD of eq. (1) over the (2w+1)^2 window, pixel coordinates outside an image clamped to its
  border (edge replication) in both images.
* A candidate is valid when the right pixel's centre lies in the image (``d <= x``); the largest
  valid index is ``kmax(x) = min(nd - 1, x - dmin)``; pixels with ``x < dmin`` have none
  ("border"). Winner-take-all picks the smallest SAD, the smallest k on ties.
* ``s_m1``/``s_p1`` are the SAD at k-1 / k+1 (-1 where that candidate is not valid).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ..errors import VoxwalkError

BIG = np.int64(1) << 40


def check_pair(left: np.ndarray, right: np.ndarray, names: tuple[str, str] = ("left", "right")) -> None:
    for name, img in zip(names, (left, right)):
        if not isinstance(img, np.ndarray) or img.ndim != 2 or img.dtype != np.uint8:
            raise VoxwalkError(f"{name} image: expected an (H, W) uint8 array, got "
                               f"{getattr(img, 'shape', type(img))} {getattr(img, 'dtype', '')}")
    if left.shape != right.shape:
        raise VoxwalkError(f"{names[1]} image: expected the size of the {names[0]} image "
                           f"{left.shape[1]}x{left.shape[0]}, got {right.shape[1]}x{right.shape[0]}")


def box_sum(img: np.ndarray, w: int) -> np.ndarray:
    """Sum over the (2w+1)^2 window of an image already padded by w on every side (exact, int64)."""
    c = np.zeros((img.shape[0] + 1, img.shape[1] + 1), dtype=np.int64)
    c[1:, 1:] = np.cumsum(np.cumsum(img.astype(np.int64), axis=0), axis=1)
    n = 2 * w + 1
    return c[n:, n:] - c[:-n, n:] - c[n:, :-n] + c[:-n, :-n]


def sad_volume(left: np.ndarray, right: np.ndarray, w: int, dmin: int, nd: int) -> np.ndarray:
    """(nd, H, W) int64 SAD of eq. (1); invalid candidates (d > x) hold ``BIG``."""
    check_pair(left, right)
    H, W = left.shape
    lp = np.pad(left, w, mode="edge").astype(np.int64)
    dmax = dmin + nd - 1
    rp = np.pad(right, ((w, w), (w + dmax, w)), mode="edge").astype(np.int64)
    vol = np.empty((nd, H, W), dtype=np.int64)
    xs = np.arange(W)
    for k in range(nd):
        d = dmin + k
        shifted = rp[:, dmax - d: dmax - d + W + 2 * w]
        vol[k] = box_sum(np.abs(lp - shifted), w)
        vol[k][:, xs < d] = BIG
    return vol


def sad_volume_vertical(left: np.ndarray, top: np.ndarray, w: int, dv_rows: np.ndarray) -> np.ndarray:
    """(len(dv_rows), H, W) int64 SAD between the left window at (x, y) and the top one at (x, y + dv)."""
    check_pair(left, top, ("left", "top"))
    H, W = left.shape
    dv_rows = np.asarray(dv_rows, dtype=np.int64)
    lp = np.pad(left, w, mode="edge").astype(np.int64)
    dvmax = int(dv_rows.max(initial=0))
    tp = np.pad(top, ((w, w + dvmax), (w, w)), mode="edge").astype(np.int64)
    vol = np.empty((len(dv_rows), H, W), dtype=np.int64)
    ys = np.arange(H)
    for k, dv in enumerate(dv_rows):
        shifted = tp[dv: dv + H + 2 * w, :]
        vol[k] = box_sum(np.abs(lp - shifted), w)
        vol[k][ys + dv > H - 1, :] = BIG
    return vol


def wta(vol: np.ndarray, dmin: int) -> dict[str, np.ndarray]:
    """Winner-take-all over a cost volume: k (-1 = border), s0, s_m1, s_p1, kmax (all int64 (H, W))."""
    nd, H, W = vol.shape
    valid = vol < BIG
    kmax = np.where(valid.any(axis=0), nd - 1 - np.argmax(valid[::-1], axis=0), -1)
    k = np.argmin(vol, axis=0)  # first minimum = smallest k on ties
    k = np.where(kmax >= 0, k, -1)
    kk = np.clip(k, 0, nd - 1)
    s0 = np.take_along_axis(vol, kk[None], 0)[0]
    sm1 = np.take_along_axis(vol, np.clip(kk - 1, 0, nd - 1)[None], 0)[0]
    sp1 = np.take_along_axis(vol, np.clip(kk + 1, 0, nd - 1)[None], 0)[0]
    sm1 = np.where((k >= 1), sm1, -1)
    sp1 = np.where((k >= 0) & (k + 1 <= kmax), sp1, -1)
    s0 = np.where(k >= 0, s0, -1)
    return {"k": k, "s0": s0, "s_m1": sm1, "s_p1": sp1, "kmax": kmax}


def match_costs(left: np.ndarray, right: np.ndarray, w: int, dmin: int, nd: int) -> dict[str, np.ndarray]:
    """Reference of the Taichi SAD + WTA kernel."""
    return wta(sad_volume(left, right, w, dmin, nd), dmin)


def subpixel(k: np.ndarray, s0: np.ndarray, sm1: np.ndarray, sp1: np.ndarray, dmin: int) -> np.ndarray:
    """Disparity [px] with the parabola fit through (k-1, k, k+1); inf where k = -1 (invalid).

    offset = (S(k-1) - S(k+1)) / (2 (S(k-1) - 2 S(k) + S(k+1))), used only when both neighbours
    exist and the curvature is positive (then |offset| <= 0.5).
    """
    a = sm1.astype(np.float64)
    c = sp1.astype(np.float64)
    b = s0.astype(np.float64)
    denom = a - 2.0 * b + c
    ok = (sm1 >= 0) & (sp1 >= 0) & (denom > 0)
    off = np.zeros(k.shape, dtype=np.float64)
    np.divide(a - c, 2.0 * denom, out=off, where=ok)
    d = (dmin + k).astype(np.float64) + off
    return np.where(k >= 0, d, np.inf).astype(np.float32)


def sharpness(s0: np.ndarray, sm1: np.ndarray, sp1: np.ndarray) -> np.ndarray:
    """Eq. (2): 1 - S(d)/((S(d-1)+S(d+1))/2), with the one existing neighbour at a range end; 0 without any."""
    a = sm1.astype(np.float64)
    c = sp1.astype(np.float64)
    n = (sm1 >= 0).astype(np.float64) + (sp1 >= 0).astype(np.float64)
    mean = (np.where(sm1 >= 0, a, 0.0) + np.where(sp1 >= 0, c, 0.0))
    out = np.zeros(s0.shape, dtype=np.float64)
    ok = (n > 0) & (mean > 0)
    np.divide(mean, n, out=mean, where=n > 0)
    np.divide(s0.astype(np.float64), mean, out=out, where=ok)
    return np.where(ok, 1.0 - out, 0.0)


def texture_map(left: np.ndarray, w: int, vertical: bool = False) -> np.ndarray:
    """Mean |central-difference gradient| over the window [grey levels / px]: |gx|, or |gx| + |gy|.

    Gradient: (I(x+1) - I(x-1)) / 2 with edge clamping; the window mean clamps coordinates too.
    """
    p = np.pad(left.astype(np.int64), 1, mode="edge")
    g = np.abs(p[1:-1, 2:] - p[1:-1, :-2])
    if vertical:
        g = g + np.abs(p[2:, 1:-1] - p[:-2, 1:-1])
    s = box_sum(np.pad(g, w, mode="edge"), w)
    return s / (2.0 * (2 * w + 1) ** 2)


def competitive(k: np.ndarray, s0: np.ndarray, dmin: int) -> np.ndarray:
    """True where the competitive filter keeps the pixel (k >= 0 only).

    Per scan line, the cell B_R(x - d) of the right pixel keeps the left pixel with the smallest
    SAD (the first one, left to right, on ties); all other left pixels pointing there are removed.
    """
    H, W = k.shape
    keep = np.zeros((H, W), dtype=bool)
    for y in range(H):
        best_s = {}
        best_x = {}
        for x in range(W):
            if k[y, x] < 0:
                continue
            xr = x - (dmin + int(k[y, x]))
            if xr not in best_s or s0[y, x] < best_s[xr]:
                best_s[xr] = s0[y, x]
                best_x[xr] = x
        for x in best_x.values():
            keep[y, x] = True
    return keep


def spike_keep(disp: np.ndarray, valid: np.ndarray, area_px: int, thd: float) -> np.ndarray:
    """True where the spike filter keeps the pixel.

    Regions: 4-connected valid pixels whose neighbours differ by at most ``thd``; a region with
    fewer than ``area_px`` pixels is removed (the paper's Spike_area / Spike_thd).
    """
    H, W = disp.shape
    label = np.full((H, W), -1, dtype=np.int64)
    keep = np.zeros((H, W), dtype=bool)
    n = 0
    for y0 in range(H):
        for x0 in range(W):
            if not valid[y0, x0] or label[y0, x0] >= 0:
                continue
            q = deque([(y0, x0)])
            label[y0, x0] = n
            members = []
            while q:
                y, x = q.popleft()
                members.append((y, x))
                for yy, xx in ((y - 1, x), (y + 1, x), (y, x - 1), (y, x + 1)):
                    if 0 <= yy < H and 0 <= xx < W and valid[yy, xx] and label[yy, xx] < 0 \
                            and abs(float(disp[yy, xx]) - float(disp[y, x])) <= thd:
                        label[yy, xx] = n
                        q.append((yy, xx))
            if len(members) >= area_px:
                ys, xs = zip(*members)
                keep[list(ys), list(xs)] = True
            n += 1
    return keep


def prefilter(img: np.ndarray, size_px: int, cap: int) -> np.ndarray:
    """clip(rint(I - mean over size x size), -cap, cap) + cap as uint8 (edge-clamped window); cap 0 = unchanged.

    Exact integers: with N = size², rint(I - S/N) = floor((2 (N I - S) + N) / 2N) (N odd: no ties).
    """
    if cap <= 0:
        return img
    r = size_px // 2
    n = (2 * r + 1) ** 2
    i = img.astype(np.int64)
    s = box_sum(np.pad(i, r, mode="edge"), r)
    v = (2 * (n * i - s) + n) // (2 * n)
    return (np.clip(v, -cap, cap) + cap).astype(np.uint8)
