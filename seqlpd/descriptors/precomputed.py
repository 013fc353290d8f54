"""The ``precomputed`` descriptor: takes each frame's descriptor from a dataset that carries
them (:class:`~seqlpd.data.descriptor_file.DescriptorFile`) instead of computing one."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from seqlpd.core.component import Params
from seqlpd.core.dataset import Dataset
from seqlpd.core.descriptor import DescriptorExtractor
from seqlpd.errors import InputError


class PrecomputedParams(Params):
    """Parameters of :class:`Precomputed`."""

    dim: int = Field(256, ge=1, description="descriptor length the dataset must provide")


class Precomputed(DescriptorExtractor[PrecomputedParams]):
    """Descriptors read from the dataset (``dataset.descriptors``); it describes no cloud."""

    name: ClassVar[str] = "precomputed"
    summary: ClassVar[str] = "descriptors given by the dataset (e.g. another network's)"
    describes_points: ClassVar[bool] = False

    @property
    def dim(self) -> int:
        """The configured length."""
        return self.params.dim

    def from_dataset(self, dataset: Dataset[Any]) -> np.ndarray:
        """The dataset's descriptors, checked against ``dim``."""
        desc = dataset.descriptors
        if desc is None:
            raise InputError(f"descriptor 'precomputed' needs a dataset that carries "
                             f"descriptors (type: descriptor_file); {dataset.name!r} has none")
        if desc.ndim != 2 or desc.shape[1] != self.dim:
            raise InputError(f"descriptor 'precomputed': the dataset's descriptors have shape "
                             f"{desc.shape}; params.dim is {self.dim}")
        return np.asarray(desc, dtype=np.float32)

    def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
        raise InputError("descriptor 'precomputed' does not describe point clouds: give it a "
                         "dataset of type 'descriptor_file'")
