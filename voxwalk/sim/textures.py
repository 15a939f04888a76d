"""Seeded, stereo-friendly surface textures and UV-mapped box meshes for PyBullet.

Correlation stereo fails on blank surfaces, so every simulated surface carries a random texture
whose cells have a fixed metric size (``texel_m``) on every face: a box is a mesh whose six faces
are mapped onto regions of one texture atlas sized in proportion to the faces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Face order of a box: (+x, -x, +y, -y, +z, -z); each face is spanned by two local axes.
_FACES = (
    (0, +1, (1, 2)), (0, -1, (1, 2)),
    (1, +1, (0, 2)), (1, -1, (0, 2)),
    (2, +1, (0, 1)), (2, -1, (0, 1)),
)
MAX_FACE_TEXELS = 2048  # cap on one face's texture side, to bound memory on huge faces


def random_texture(shape_hw: tuple[int, int], rng: np.random.Generator, contrast: float = 1.0,
                   blur_texels: float = 0.6, base_rgb: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> np.ndarray:
    """uint8 (H, W, 3) random grey texture tinted by ``base_rgb``."""
    import cv2

    h, w = shape_hw
    t = rng.random((h, w)).astype(np.float32)
    if blur_texels > 0:
        t = cv2.GaussianBlur(t, (0, 0), blur_texels)
        t = (t - t.min()) / max(float(t.max() - t.min()), 1e-6)
    t = 0.5 + contrast * (t - 0.5)
    rgb = np.clip(t[:, :, None] * np.asarray(base_rgb, np.float32)[None, None, :] * 255.0, 0, 255)
    return rgb.astype(np.uint8)


def chessboard_texture(inner_corners: tuple[int, int], px_per_square: int = 32,
                       margin_squares: int = 1) -> np.ndarray:
    """uint8 (H, W, 3) chessboard with a white border of ``margin_squares`` squares."""
    cols, rows = inner_corners[0] + 1, inner_corners[1] + 1
    sq = np.indices((rows, cols)).sum(axis=0) % 2 == 0
    img = np.where(sq, 0, 255).astype(np.uint8)
    img = np.kron(img, np.ones((px_per_square, px_per_square), np.uint8))
    m = margin_squares * px_per_square
    img = np.pad(img, ((m, m), (m, m)), constant_values=255)
    return np.repeat(img[:, :, None], 3, axis=2)


@dataclass
class TexturedMesh:
    vertices: np.ndarray  # (V, 3) local coordinates [m]
    normals: np.ndarray   # (V, 3)
    uvs: np.ndarray       # (V, 2) in [0, 1]
    indices: np.ndarray   # (T*3,) int
    texture: np.ndarray   # uint8 (H, W, 3)


def box_mesh(size_m: tuple[float, float, float], texel_m: float, rng: np.random.Generator,
             contrast: float = 1.0, blur_texels: float = 0.6, front_image: np.ndarray | None = None,
             base_rgb=(1.0, 1.0, 1.0)) -> TexturedMesh:
    """A box centred at the origin with its own texture atlas.

    ``front_image`` (uint8 RGB), if given, is put on the -x face (the face a camera at -x sees,
    e.g. a chessboard) instead of random texture.
    """
    half = np.asarray(size_m, dtype=np.float64) / 2.0
    faces_px = []
    for axis, sign, (a, b) in _FACES:
        wa = int(np.clip(np.ceil(2 * half[a] / texel_m), 1, MAX_FACE_TEXELS))
        wb = int(np.clip(np.ceil(2 * half[b] / texel_m), 1, MAX_FACE_TEXELS))
        if front_image is not None and axis == 0 and sign < 0:
            wb, wa = front_image.shape[0], front_image.shape[1]
        faces_px.append((wa, wb))
    atlas_w = sum(w for w, _ in faces_px) + len(faces_px)  # 1 px gap between faces
    atlas_h = max(h for _, h in faces_px)
    atlas = random_texture((atlas_h, atlas_w), rng, contrast, blur_texels, base_rgb)
    verts, norms, uvs, idx = [], [], [], []
    x0 = 0
    for (axis, sign, (a, b)), (wa, wb) in zip(_FACES, faces_px):
        if front_image is not None and axis == 0 and sign < 0:
            atlas[:wb, x0:x0 + wa] = front_image
        # texel centres of this face's region, as UVs (v measured from the top row of the image)
        u0, u1 = (x0 + 0.5) / atlas_w, (x0 + wa - 0.5) / atlas_w
        v0, v1 = 0.5 / atlas_h, (wb - 0.5) / atlas_h
        n = np.zeros(3)
        n[axis] = sign
        base = len(verts)
        for (ca, cb, uu, vv) in ((-1, -1, u0, v1), (1, -1, u1, v1), (1, 1, u1, v0), (-1, 1, u0, v0)):
            p = np.zeros(3)
            p[axis] = sign * half[axis]
            p[a] = ca * half[a]
            p[b] = cb * half[b]
            if axis == 0 and sign < 0:  # -x face seen from -x: image left = +y, image up = +z
                p[a] = -ca * half[a]
            verts.append(p)
            norms.append(n)
            uvs.append((uu, vv))
        # winding: counter-clockwise seen from outside
        tri = [0, 1, 2, 0, 2, 3]
        e1 = verts[base + 1] - verts[base]
        e2 = verts[base + 2] - verts[base]
        if np.dot(np.cross(e1, e2), n) < 0:
            tri = [0, 2, 1, 0, 3, 2]
        idx.extend(base + t for t in tri)
        x0 += wa + 1
    return TexturedMesh(np.asarray(verts), np.asarray(norms), np.asarray(uvs), np.asarray(idx, np.int32), atlas)
