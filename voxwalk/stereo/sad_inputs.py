"""The SAD kernel's inputs: the padded left image, the column-reversed right image and (trinocular)
the transposed top image, from uint8 images (:func:`input_kernel`), or pre-filtered on the way
(:func:`prefilter_input_kernel`). Layouts as :class:`voxwalk.stereo.sad_kernel.SadLayout` describes.
"""

import functools
from typing import TYPE_CHECKING

from ..backend import ensure_taichi

if TYPE_CHECKING:  # (no `from __future__ import annotations`: Taichi reads the kernels' annotations)
    from .sad_kernel import SadLayout

@functools.lru_cache(maxsize=None)
def input_kernel(layout: "SadLayout"):
    """``inputs(Lp, Rs, Tt, left, right, top)``: the SAD kernel's inputs from uint8 (H, W) images,
    edge-clamped: the padded left image ``Lp`` (int32), the column-reversed right image ``Rs``
    (``Rs[row, u] = R(row, U0 - dmin - u)``) and, with the vertical pair, the transposed top image
    ``Tt``, rows ``yp`` and ``yp + 1`` in one integer (``sad_kernel.TOP_SHIFT``; otherwise ``Tt``
    and ``top`` are not read)."""
    from .sad_kernel import TOP_SHIFT

    ti = ensure_taichi()
    L = layout
    H, W, w, dmin, P, U0 = L.height_px, L.width_px, L.window_half_px, L.min_disparity_px, L.pad_rows, L.u0
    TRI = bool(L.vertical)

    @ti.kernel
    def inputs(Lp: ti.template(), Rs: ti.template(), Tt: ti.template(), lim: ti.types.ndarray(dtype=ti.u8, ndim=2),
               rim: ti.types.ndarray(dtype=ti.u8, ndim=2), tim: ti.types.ndarray(dtype=ti.u8, ndim=2)):
        for yp, xi in Lp:
            Lp[yp, xi] = ti.cast(lim[ti.min(ti.max(yp - P, 0), H - 1), ti.min(ti.max(xi - w - 1, 0), W - 1)], ti.i32)
        for yp, u in Rs:
            Rs[yp, u] = rim[ti.min(ti.max(yp - P, 0), H - 1), ti.min(ti.max(U0 - dmin - u, 0), W - 1)]
        if ti.static(TRI):
            for xi, yp in Tt:
                xc = ti.min(ti.max(xi - w - 1, 0), W - 1)
                Tt[xi, yp] = ti.cast(tim[ti.min(ti.max(yp - P, 0), H - 1), xc], ti.i32) | (
                    ti.cast(tim[ti.min(ti.max(yp + 1 - P, 0), H - 1), xc], ti.i32) << TOP_SHIFT)

    return inputs


# rint(I - S/N) in float32 is exact while the worst rounding error (|I - S/N| <= 255: 255 x 2^-23
# for the product by 1/N, 2^-17 for the + 0.5) stays below 1/(2N), the distance of (I - S/N) + 0.5
# from an integer (N odd): N < 13000; the integer division beyond
FLOAT_EXACT_MAX_N = 12000
ROW_ITERATIONS = 4   # per image row: Taichi's CPU range-for runs on one thread below ~1024 iterations
EDGE_ITERATIONS = 64  # per padding row (the same reason)


def _prefilter_func(size_px: int, cap: int):
    """``pre(v, s)`` (a ``ti.func``): the pre-filtered value of pixel value v with window sum s
    (see :func:`prefilter_input_kernel`); v itself with ``cap`` 0."""
    ti = ensure_taichi()
    rp = int(size_px) // 2
    Np = (2 * rp + 1) ** 2
    cap = int(cap)
    use_float = Np <= FLOAT_EXACT_MAX_N
    inv = 1.0 / Np

    @ti.func
    def pre(v, s):
        out = v
        if ti.static(cap > 0):
            if ti.static(use_float):
                q = ti.cast(ti.floor(ti.cast(v * Np - s, ti.f32) * inv + 0.5), ti.i32)
                out = ti.min(ti.max(q, -cap), cap) + cap
            else:
                # floor division of a number made positive (+ 2N * 256): a plain truncating one
                q = ti.raw_div(2 * (v * Np - s) + Np + 2 * Np * 256, 2 * Np) - 256
                out = ti.min(ti.max(q, -cap), cap) + cap
        return out

    return pre


def _top_funcs(layout: "SadLayout", top_rows: int, pre):
    """``(top_row(Tt, top, tsum, y, yp), top_column(Tt, xi))`` (``ti.func``): the pre-filtered
    top image's row y written into column yp of the transposed ``Tt`` (edge columns clamped),
    then, once all rows are there, column xi's entries joined with the next row's
    (``sad_kernel.TOP_SHIFT``; rows beyond the image: the first and the last row)."""
    from .sad_kernel import TOP_SHIFT

    ti = ensure_taichi()
    L = layout
    H, W, w, P, XS, TR = L.height_px, L.width_px, L.window_half_px, L.pad_rows, L.sum_columns, int(top_rows)

    @ti.func
    def top_row(Tt: ti.template(), tim: ti.template(), tsum: ti.template(), y, yp):
        for x in range(W):
            Tt[x + w + 1, yp] = pre(ti.cast(tim[y, x], ti.i32), tsum[y, x])
        for xi in range(w + 1):
            Tt[xi, yp] = Tt[w + 1, yp]
        for xi in range(w + 1 + W, XS):
            Tt[xi, yp] = Tt[w + W, yp]

    @ti.func
    def top_column(Tt: ti.template(), xi):
        first = Tt[xi, P]
        for yp in range(P, H - 1 + P):  # in row order: row yp + 1 is still alone when read
            Tt[xi, yp] = Tt[xi, yp] | (Tt[xi, yp + 1] << TOP_SHIFT)
        last = Tt[xi, H - 1 + P] | (Tt[xi, H - 1 + P] << TOP_SHIFT)
        for yp in range(P):
            Tt[xi, yp] = first | (first << TOP_SHIFT)
        for yp in range(H - 1 + P, TR):
            Tt[xi, yp] = last

    return top_row, top_column


@functools.lru_cache(maxsize=None)
def prefilter_input_kernel(layout: "SadLayout", size_px: int, cap: int, top_rows: int = 0):
    """``prep(Lp, Rs, Tt, left, right, top, lsum, rsum, tsum)``: pre-filter + the padded inputs
    of the horizontal pair in one pass, and with the vertical pair (``layout.vertical``) the
    transposed top image ``Tt`` of ``top_rows`` rows as :func:`input_kernel` writes it (otherwise
    ``Tt``, ``top`` and ``tsum`` are not read).

    Same definition as :func:`reference.prefilter`: rint(I - S/N) = floor((2 (N I - S) + N) / 2N)
    (no ties since N is odd), S = the ``size_px`` window sum given by the caller (``lsum`` /
    ``rsum``, OpenCV's integer box filter, SIMD), computed in float32 where that is exact
    (:data:`FLOAT_EXACT_MAX_N`). Each row is written straight into the padded left image and the
    reversed right image, rows spread over the threads: the interior columns without clamped
    indices, then the edge columns and the padding rows as copies (measured in one process, one
    thread, 616x472: 2.6 ms with clamped indices and the integer division, 1.7 ms so); ``cap`` 0
    = no pre-filter.
    """
    ti = ensure_taichi()
    L = layout
    H, W, w, dmin, P, U0 = L.height_px, L.width_px, L.window_half_px, L.min_disparity_px, L.pad_rows, L.u0
    XS, RW = L.sum_columns, L.right_columns
    TRI = bool(L.vertical)
    G, GE = ROW_ITERATIONS, EDGE_ITERATIONS
    pre = _prefilter_func(size_px, cap)
    top_row, top_column = _top_funcs(layout, int(top_rows), pre)
    R0 = U0 - dmin                       # Rs[., u] = R(., R0 - u): u = R0 - x
    XR0, XR1 = max(0, R0 - RW + 1), min(W, R0 + 1)   # the columns x stored in Rs

    @ti.kernel
    def prep(Lp: ti.template(), Rs: ti.template(), Tt: ti.template(), lim: ti.types.ndarray(dtype=ti.u8, ndim=2),
             rim: ti.types.ndarray(dtype=ti.u8, ndim=2), tim: ti.types.ndarray(dtype=ti.u8, ndim=2),
             lsum: ti.types.ndarray(dtype=ti.i32, ndim=2), rsum: ti.types.ndarray(dtype=ti.i32, ndim=2),
             tsum: ti.types.ndarray(dtype=ti.i32, ndim=2)):
        for t in range(H * G):
            if t % G == 0:
                y = t // G
                yp = y + P
                if ti.static(TRI):
                    top_row(Tt, tim, tsum, y, yp)
                for x in range(W):
                    Lp[yp, x + w + 1] = pre(ti.cast(lim[y, x], ti.i32), lsum[y, x])
                for x in range(XR0, XR1):
                    Rs[yp, R0 - x] = ti.cast(pre(ti.cast(rim[y, x], ti.i32), rsum[y, x]), ti.u8)
                # edge columns: the first and the last pixel's values
                l0, l1 = Lp[yp, w + 1], Lp[yp, w + W]
                for xi in range(w + 1):
                    Lp[yp, xi] = l0
                for xi in range(w + 1 + W, XS):
                    Lp[yp, xi] = l1
                r0 = ti.cast(pre(ti.cast(rim[y, 0], ti.i32), rsum[y, 0]), ti.u8)
                r1 = ti.cast(pre(ti.cast(rim[y, W - 1], ti.i32), rsum[y, W - 1]), ti.u8)
                for u in range(R0 - XR1 + 1):
                    Rs[yp, u] = r1
                for u in range(R0 + 1, RW):
                    Rs[yp, u] = r0
        # padding rows: copies of the first and the last image row
        for t in range(2 * P * GE):
            if t % GE == 0:
                j = t // GE
                src, dst = P, j
                if j >= P:
                    src, dst = H - 1 + P, H + j
                for xi in range(XS):
                    Lp[dst, xi] = Lp[src, xi]
                for u in range(RW):
                    Rs[dst, u] = Rs[src, u]
        if ti.static(TRI):
            # per column, in row order: each entry joined with the next row (rows beyond the image:
            # the first and the last row); columns spread over the threads (GE iterations each)
            for t in range(XS * GE):
                if t % GE == 0:
                    top_column(Tt, t // GE)

    return prep


def window_sums(images, size_px: int, cap: int, pool=None) -> list:
    """The pre-filter's window sums of uint8 images (OpenCV's exact integer box filter, ``size_px``
    odd, edge replication) for :func:`prefilter_input_kernel`: the first image's on this thread,
    the others' on ``pool`` (an executor) if given; zeros with ``cap`` 0 (no pre-filter)."""
    import cv2
    import numpy as np

    if cap <= 0:
        return [np.zeros(images[0].shape, dtype=np.int32)] * len(images)
    box = lambda im: cv2.boxFilter(im, cv2.CV_32S, (size_px, size_px), normalize=False,  # noqa: E731
                                   borderType=cv2.BORDER_REPLICATE)
    jobs = [pool.submit(box, im) for im in images[1:]] if pool is not None else []
    first = box(images[0])
    return [first] + ([j.result() for j in jobs] if pool is not None else [box(im) for im in images[1:]])


def prefilter_size(size_px: int, cap: int) -> tuple[int, int]:
    """(window, cap) as :func:`prefilter_input_kernel` and :func:`window_sums` take them: the
    window rounded to the odd size at or above ``size_px``."""
    return int(size_px) // 2 * 2 + 1, int(cap)


def check_size(left, shape: tuple[int, int]) -> None:
    """A one-line error unless the left image has a kernel's compiled ``shape`` (H, W)."""
    from ..errors import VoxwalkError

    if left.shape != tuple(shape):
        raise VoxwalkError(f"left image: expected {shape[1]}x{shape[0]} (this matcher's size), "
                           f"got {left.shape[1]}x{left.shape[0]}")
