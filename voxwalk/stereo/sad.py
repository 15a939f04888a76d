"""Binocular SAD + winner-take-all (eq. 1), same definitions as :mod:`voxwalk.stereo.reference`.

:class:`SadMatcher` holds the fields of one image size and disparity range: the inputs of the
SAD kernel (the padded left image, the column-reversed right image; optionally pre-filtered,
:meth:`SadMatcher.build_prep`), its running sums and its outputs. The kernels are the cached ones
of :mod:`voxwalk.stereo.sad_kernel` (row bands, running column and row sums, 16-lane packed
winner-take-all). Fields are allocated once per (image size, w, disparity range) and reused
across frames.
"""

import numpy as np

from ..backend import ensure_taichi
from ..errors import VoxwalkError
from .filters import POST_LANES, Filtered, WtaCosts, filter_args
from .reference import check_pair
from .sad_inputs import check_size, input_kernel, prefilter_input_kernel, prefilter_size, window_sums
from .sad_kernel import BIG, GRAIN, LANES, SadLayout, fused_kernel, kmax_table, sad_kernel

__all__ = ["GRAIN", "LANES", "SadMatcher"]


class SadMatcher:
    """SAD + WTA for one image size and disparity range; call :meth:`compute` per frame."""

    def __init__(self, height_px: int, width_px: int, window_half_px: int, min_disparity_px: int,
                 num_disparities: int, bands: int | None = None, lanes: int = LANES):
        import os

        ti = ensure_taichi()
        H, W, w, dmin, nd = int(height_px), int(width_px), int(window_half_px), int(min_disparity_px), int(num_disparities)
        if H < 1 or W < 1:
            raise VoxwalkError(f"image size: expected at least 1x1 pixels, got {W}x{H}")
        if dmin < 0 or nd < 2:
            raise VoxwalkError(f"disparity range: expected min >= 0 and at least 2 disparities, got min {dmin}, {nd}")
        if dmin >= W:
            raise VoxwalkError(f"disparity range: the smallest disparity {dmin} px does not fit a {W} px wide image")
        NB = int(bands or os.cpu_count() or 1)
        NB = max(1, min(NB, H))
        layout = SadLayout(H, W, w, dmin, nd, NB, lanes=int(lanes))
        V, KB, bits = layout.lanes, layout.blocks, layout.bits
        if (2 * w + 1) ** 2 * 255 * (1 << bits) >= BIG:
            raise VoxwalkError(f"window_half_px {w} with {nd} disparities: the packed SAD would overflow 32 bits")
        self.shape = (H, W)
        self.params = dict(w=w, dmin=dmin, nd=nd, bands=NB)
        P, XS = layout.pad_rows, layout.sum_columns
        f = ti.field
        self.Lp = f(ti.i32, shape=(H + 2 * P, XS))
        # right image, column-reversed and edge-clamped: Rs[row, u] = R(row, U0 - dmin - u)
        self.Rs = ti.field(ti.u8, shape=(H + 2 * P, layout.right_columns))
        self.cs = ti.Vector.field(V, ti.i32, shape=(NB, XS, KB))
        # padded by 4 vectors (128 B) so that the bands never write the same cache line
        self.Srow = ti.Vector.field(V, ti.i32, shape=(NB, KB + 4))
        self.kidx = ti.Vector.field(V, ti.i32, shape=KB)
        self.k_out = f(ti.i32, shape=(H, W))
        self.s0 = f(ti.i32, shape=(H, W))
        self.sm1 = f(ti.i32, shape=(H, W))
        self.sp1 = f(ti.i32, shape=(H, W))
        self.kmax = f(ti.i32, shape=(H, W))
        ki = np.arange(KB * V, dtype=np.int64).reshape(KB, V)
        ki[ki >= nd] = BIG
        self.kidx.from_numpy(ki.astype(np.int32))
        self._kmax = kmax_table(layout)
        self.kmax.from_numpy(self._kmax)
        self.layout = layout
        inputs = input_kernel(layout)
        self._inputs = lambda left, right: inputs(self.Lp, self.Rs, self.Lp, left, right, left)
        sad = sad_kernel(layout)
        # the vertical pair's buffers are not read: any fields stand in for them
        args = (self.Lp, self.Rs, self.cs, self.Srow, self.kidx, self.k_out, self.s0, self.sm1, self.sp1,
                self.Lp, self.cs, self.Srow, self.Srow, self.kidx, self.kidx, self.kidx)
        self._sad_kernel = lambda: sad(*args)

    def build_prep(self, prefilter_size_px: int, prefilter_cap: int) -> None:
        """Compile :meth:`run_prepared`'s kernel: pre-filter + the padded SAD inputs in one pass
        (:func:`~voxwalk.stereo.sad_kernel.prefilter_input_kernel`)."""
        self._prep_size = prefilter_size(prefilter_size_px, prefilter_cap)
        prep = prefilter_input_kernel(self.layout, *self._prep_size)
        # the top image's arguments are not read without the vertical pair: any stand in
        self._prep_kernel = lambda left, right, ls, rs: prep(self.Lp, self.Rs, self.Lp, left, right, left, ls, rs, ls)

    def prepare(self, left: np.ndarray, right: np.ndarray, pool=None) -> None:
        """Pre-filter the raw images into the SAD kernel's inputs (see :meth:`build_prep`).

        ``pool``: an executor; the right image's window sums are then computed beside the left's.
        """
        check_pair(left, right)
        check_size(left, self.shape)
        left, right = np.ascontiguousarray(left), np.ascontiguousarray(right)
        self._prep_kernel(left, right, *window_sums((left, right), *self._prep_size, pool))

    def run_prepared(self, left: np.ndarray, right: np.ndarray, pool=None) -> None:
        """Pre-filter and match from the raw images (see :meth:`build_prep`); results in the fields."""
        self.prepare(left, right, pool)
        self._sad_kernel()

    def build_fused(self) -> None:
        """Allocate and compile :meth:`run_fused`'s kernel (SAD + WTA + the filters,
        :func:`~voxwalk.stereo.sad_kernel.fused_kernel`): one-row cost buffers and competitive
        cells per band."""
        ti = ensure_taichi()
        (H, W), NB = self.shape, self.layout.bands
        PL = POST_LANES
        XB = (W + PL - 1) // PL
        self.k_row, self.s0_row, self.sm1_row, self.sp1_row, self.kmax_row = (
            ti.Vector.field(PL, ti.i32, shape=(NB, XB)) for _ in range(5))
        self.cell_s, self.cell_x = (ti.field(ti.i32, shape=(NB, W)) for _ in range(2))
        kmax = np.full(XB * PL, -1, dtype=np.int32)
        kmax[:W] = self._kmax[0]
        self.kmax_row.from_numpy(np.ascontiguousarray(np.broadcast_to(kmax.reshape(XB, PL), (NB, XB, PL))))
        self._fused = fused_kernel(self.layout)
        self._no_tex = np.zeros((H, W), dtype=np.float32)

    def run_fused(self, texture: np.ndarray | None, cfg) -> Filtered:
        """Match the inputs left by :meth:`prepare` and filter them in the same kernel: the
        :class:`~voxwalk.stereo.filters.Filtered` that ``PostFilter.run(self.costs, texture, cfg)``
        gives after :meth:`run_prepared` (the same arrays; the cost fields are not written)."""
        H, W = self.shape
        out = Filtered.empty(H, W)
        self._fused(self.Lp, self.Rs, self.cs, self.Srow, self.kidx, self.k_row, self.s0_row, self.sm1_row,
                    self.sp1_row, self.kmax_row, self.cell_s, self.cell_x,
                    *filter_args(cfg, texture, self._no_tex, int(self.params["dmin"])), *out.kernel_outputs())
        return out

    def upload(self, left: np.ndarray, right: np.ndarray) -> None:
        """The images into the SAD kernel's inputs (padded left, reversed right), not pre-filtered."""
        check_pair(left, right)
        check_size(left, self.shape)
        self._inputs(np.ascontiguousarray(left), np.ascontiguousarray(right))

    def compute(self, left: np.ndarray, right: np.ndarray) -> dict[str, np.ndarray]:
        """k (-1 = border), s0, s_m1, s_p1 (int32 (H, W)), as :func:`reference.match_costs` (plus kmax)."""
        self.upload(left, right)
        self._sad_kernel()
        return {"k": self.k_out.to_numpy(), "s0": self.s0.to_numpy(), "s_m1": self.sm1.to_numpy(),
                "s_p1": self.sp1.to_numpy(), "kmax": self._kmax.copy()}

    @property
    def costs(self) -> WtaCosts:
        """The last match's winner-take-all costs (this matcher's fields) for :class:`PostFilter`."""
        return WtaCosts(self.k_out, self.s0, self.sm1, self.sp1, self.kmax, self.params["dmin"])

    def run(self, left: np.ndarray, right: np.ndarray) -> None:
        """Match and leave the result in the fields (:attr:`costs`) for :class:`PostFilter`."""
        self.upload(left, right)
        self._sad_kernel()
