"""Bird's-eye-view density images as a dataset (the layout of BEVPlace's KITTI data).

A folder holds ``imgs/NNNNNN.png`` (151 x 151 uint8, one pixel per 0.4 m cell, the sensor at
pixel (75, 75), row ``75 - floor(x / 0.4)``, column ``75 - floor(y / 0.4)``) and ``poses.txt``
(LiDAR poses, 12 numbers per line). Each image becomes a flat pseudo-scan: one point at the
centre of every non-empty cell, ``(x, y, 0, value / 255)``, so any descriptor that projects a
scan to the ground plane (``bev_polar``) reads real images and simulated scans alike.
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import numpy as np
from pydantic import Field

from seqlpd.core.component import Params
from seqlpd.core.dataset import Dataset
from seqlpd.errors import DataError
from seqlpd.types import Frame

#: Image size and cell of the BEVPlace layout.
SIZE, CELL, CENTRE = 151, 0.4, 75


class BEVFolderParams(Params):
    """Parameters of :class:`BEVFolder`."""

    path: str = Field(description="folder with imgs/NNNNNN.png and poses.txt")
    period: float = Field(0.1, gt=0, description="seconds between frames (KITTI: 0.1)")


class BEVFolder(Dataset[BEVFolderParams]):
    """A sequence of BEV density images with poses."""

    name: ClassVar[str] = "bev_images"
    summary: ClassVar[str] = "BEV density images (BEVPlace KITTI layout) as flat pseudo-scans"

    def __init__(self, **params: object) -> None:
        super().__init__(**params)
        from seqlpd.data.poses import read_kitti_poses

        root = Path(self.params.path).expanduser()
        self.files = sorted((root / "imgs").glob("*.png"))
        if not self.files:
            raise DataError(f"{root}: no imgs/*.png images (expected the BEVPlace layout: "
                            f"imgs/NNNNNN.png and poses.txt)")
        self._poses = read_kitti_poses(root / "poses.txt")
        if len(self._poses) != len(self.files):
            raise DataError(f"{root}: {len(self.files)} images but {len(self._poses)} poses in "
                            f"{root / 'poses.txt'}")

    def __len__(self) -> int:
        return len(self.files)

    def __getitem__(self, index: int) -> Frame:
        i = range(len(self))[index]
        img = read_bev(self.files[i])
        rows, cols = np.nonzero(img)
        x = (CENTRE - rows + 0.5) * CELL
        y = (CENTRE - cols + 0.5) * CELL
        pts = np.c_[x, y, np.zeros_like(x), img[rows, cols] / 255.0].astype(np.float32)
        return Frame(i, pts, i * self.params.period, self._poses[i])

    @property
    def poses(self) -> np.ndarray:
        """LiDAR poses of the frames."""
        return self._poses

    @property
    def timestamps(self) -> np.ndarray:
        """``index * period`` seconds (the images carry no times)."""
        return np.arange(len(self)) * self.params.period


def read_bev(path: Path) -> np.ndarray:
    """One BEV image as a ``(151, 151)`` uint8 array; other sizes or files are errors."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            if im.format != "PNG":
                raise DataError(f"{path}: a {im.format} image; BEV images must be PNG")
            img = np.asarray(im.convert("L"))
    except (UnidentifiedImageError, OSError) as exc:
        raise DataError(f"{path}: not a readable PNG image ({exc})") from exc
    if img.shape != (SIZE, SIZE):
        raise DataError(f"{path}: image of {img.shape[1]} x {img.shape[0]} pixels; the BEV "
                        f"layout is {SIZE} x {SIZE} (0.4 m cells, sensor at the centre)")
    return img
