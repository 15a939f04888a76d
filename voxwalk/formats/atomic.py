"""Atomic writes: write to a temporary file in the same folder, then rename.

A crash or an error never leaves a half-written output under the final name.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from ..errors import VoxwalkError


def current_umask() -> int:
    """The process umask (read without changing it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    ``suffix`` defaults to ``path``'s own suffix so that writers that pick the format from the
    extension (OpenCV, Open3D) still do.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=suffix if suffix is not None else path.suffix,
                               dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    os.chmod(tmp_path, 0o666 & ~current_umask())  # mkstemp makes 0600; outputs get normal permissions
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def atomic_write_text(path: str | Path, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _strict(obj: Any) -> Any:
    """NaN/inf floats -> None, so that every JSON we write is strict JSON (RFC 8259)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_strict(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _strict(obj.tolist())
    if isinstance(obj, np.floating):
        return _strict(float(obj))
    return obj


def atomic_write_json(path: str | Path, obj: Any) -> Path:
    """Strict JSON: a non-finite float is written as null (``json.dumps`` would write NaN)."""
    return atomic_write_text(path, json.dumps(_strict(obj), indent=2, default=_json_default, allow_nan=False) + "\n")


def read_json(path: str | Path, what: str = "file") -> Any:
    """Parse a JSON file; one-line errors naming the file: ``no such <what>`` / not valid JSON."""
    path = Path(path)

    def refuse_constant(name: str) -> Any:  # NaN, Infinity: not JSON (RFC 8259)
        raise ValueError(f"{name} is not a JSON number")

    try:
        return json.loads(path.read_bytes().decode("utf-8"), parse_constant=refuse_constant)
    except FileNotFoundError:
        raise VoxwalkError(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise VoxwalkError(f"{path}: expected a {what}, got a folder") from None
    except OSError as e:
        raise VoxwalkError(f"{path}: cannot read {what} ({e.strerror})") from None
    except UnicodeDecodeError as e:
        raise VoxwalkError(f"{path}: not valid JSON (not UTF-8 text at byte {e.start})") from None
    except json.JSONDecodeError as e:
        raise VoxwalkError(f"{path}: not valid JSON (line {e.lineno}: {e.msg})") from None
    except ValueError as e:
        raise VoxwalkError(f"{path}: not valid JSON ({e})") from None
    except RecursionError:
        raise VoxwalkError(f"{path}: not valid JSON (nested too deeply)") from None


def atomic_write_npz(path: str | Path, **arrays: Any) -> Path:
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)
    return Path(path)


def atomic_write_image(path: str | Path, image: np.ndarray) -> Path:
    """PNG (8 or 16 bit, grey, RGB or RGBA in RGB order) through OpenCV."""
    import cv2

    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 3:
        img = img[:, :, ::-1]
    elif img.ndim == 3 and img.shape[2] == 4:
        img = img[:, :, [2, 1, 0, 3]]
    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), np.ascontiguousarray(img)):
            raise OSError(f"{path}: OpenCV could not write the image")
    return Path(path)
