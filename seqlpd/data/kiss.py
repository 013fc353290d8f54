"""Optional adapter over kiss-icp's dataloaders (ROS 1/2 bags, MCAP, MulRan, NCLT, ...)."""

from __future__ import annotations

import importlib
import logging
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from seqlpd.core.component import Params
from seqlpd.core.dataset import Dataset
from seqlpd.data.formats import finalize_points
from seqlpd.data.kitti import check_index
from seqlpd.errors import DataError
from seqlpd.types import Frame

logger = logging.getLogger(__name__)


def _kiss_datasets() -> Any:
    try:
        return importlib.import_module("kiss_icp.datasets")
    except ImportError as exc:
        raise DataError("the 'kiss' dataset needs kiss-icp: pip install 'seqlpd[kiss]' "
                        f"(or pip install kiss-icp); import failed: {exc}") from exc


class KissDatasetParams(Params):
    """Parameters of :class:`KissDataset`."""

    path: str
    dataloader: str = "generic"
    sequence: str | None = None
    topic: str | None = None


class KissDataset(Dataset[KissDatasetParams]):
    """Any dataloader of ``kiss_icp.datasets`` (``dataloader`` names it, e.g. ``rosbag``).

    Points are the loader's xyz (float32); poses come from its ``gt_poses`` when it has them
    (kiss-icp gives them in the LiDAR frame).
    """

    name: ClassVar[str] = "kiss"

    def __init__(self, **params: object) -> None:
        super().__init__(**params)
        p = self.params
        mod = _kiss_datasets()
        names = list(mod.available_dataloaders())
        if p.dataloader not in names:
            raise DataError(f"kiss-icp has no dataloader {p.dataloader!r}; available: "
                            f"{', '.join(sorted(names))}")
        kwargs: dict[str, Any] = {}
        if p.sequence is not None:
            kwargs["sequence"] = p.sequence
        if p.topic is not None:
            kwargs["topic"] = p.topic
        try:
            self.loader = mod.dataset_factory(dataloader=p.dataloader,
                                              data_dir=Path(p.path).expanduser(), **kwargs)
        except (OSError, ValueError, KeyError, AssertionError) as exc:
            raise DataError(f"{p.path}: kiss-icp dataloader {p.dataloader!r} failed: {exc}") \
                from exc
        gt = getattr(self.loader, "gt_poses", None)
        self._poses = None if gt is None else np.asarray(gt, dtype=np.float64)
        if self._poses is not None and len(self._poses) != len(self.loader):
            raise DataError(f"{p.path}: kiss-icp gave {len(self._poses)} poses for "
                            f"{len(self.loader)} scans")

    def __len__(self) -> int:
        return len(self.loader)

    def __getitem__(self, index: int) -> Frame:
        i = check_index(index, len(self))
        item = self.loader[i]
        pts = item[0] if isinstance(item, tuple) else item
        source = f"{self.params.path} frame {i}"
        pts = finalize_points(np.asarray(pts)[:, :3], source)
        pose = None if self._poses is None else self._poses[i].copy()
        return Frame(index=i, points=pts, timestamp=None, pose=pose)

    @property
    def poses(self) -> np.ndarray | None:
        """The loader's ground-truth poses, or None."""
        return None if self._poses is None else self._poses.copy()
