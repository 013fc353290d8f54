"""Learned global descriptors: PointNetVLAD, LPD-Light and LPD-Net (torch imported lazily).

Each cloud is brought to ``num_points`` points (voxel downsampling plus random fill, as the
submaps are made) and normalised (centred, mean radius 0.5, clipped to [-1, 1]^3) unless
``normalise`` is off; LPD models add the local features of the normalised cloud. Clouds run
through the network in batches of ``batch_size`` under ``torch.inference_mode``.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np
from pydantic import Field

from seqlpd.core.component import Params
from seqlpd.core.descriptor import DescriptorExtractor
from seqlpd.descriptors.threads import single_threaded_blas
from seqlpd.errors import DataError, InputError

if TYPE_CHECKING:
    from torch import nn

logger = logging.getLogger(__name__)

WEIGHTS_DIR = Path(__file__).resolve().parents[1] / "assets" / "weights"
MANIFEST = WEIGHTS_DIR / "manifest.json"
DEFAULT_POINTS = 4096


def shipped_weights() -> dict[str, dict[str, Any]]:
    """The manifest of shipped checkpoints, by name (empty when none are shipped)."""
    if not MANIFEST.is_file():
        return {}
    return dict(json.loads(MANIFEST.read_text()).get("models", {}))


def resolve_weights(weights: str, architecture: str) -> Path:
    """A path, or the name of a shipped checkpoint (its sha256 is checked), to a file."""
    shipped = shipped_weights()
    if weights in shipped:
        entry = shipped[weights]
        path = WEIGHTS_DIR / entry["file"]
        if not path.is_file():
            raise DataError(f"shipped checkpoint '{weights}' is listed in {MANIFEST} but "
                            f"{path} is missing; reinstall seqlpd")
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        if digest != entry["sha256"]:
            raise DataError(f"shipped checkpoint {path} has sha256 {digest}, the manifest says "
                            f"{entry['sha256']}: the file is corrupt or was replaced")
        return path
    path = Path(os.path.expanduser(weights))
    if not path.is_file():
        names = ", ".join(shipped) or "(none shipped)"
        raise DataError(f"weights '{weights}' for {architecture}: no such file and no shipped "
                        f"checkpoint of that name; shipped: {names}")
    return path


class LearnedParams(Params):
    """Parameters shared by the learned descriptors."""

    weights: str | None = Field(
        "auto", description="checkpoint path, or a shipped checkpoint's name; 'auto': the "
        "shipped one of this architecture if any; null: untrained (for training/tests)")
    device: Literal["auto", "cpu", "cuda"] = "auto"
    batch_size: int = Field(8, ge=1)
    num_points: int | None = Field(
        None, ge=32, description="points per cloud fed to the network; default: the size "
        "the checkpoint was trained at (its config's data.num_points), else 4096")
    output_dim: int = Field(256, ge=1)
    resample: bool = Field(True, description="bring clouds to num_points; if false, other "
                           "sizes are an error")
    normalise: bool = Field(True, description="centre and scale each cloud as the "
                            "PointNetVLAD submaps are")
    remove_ground: bool = Field(False, description="remove each cloud's ground plane "
                                "(RANSAC) first, as the training submaps were; for raw scans, "
                                "not for submaps that are already ground-free")
    canonical_yaw: bool | None = Field(
        None, description="turn each cloud to its canonical heading (PCA of x-y, signed by "
        "skewness) before the network; default: as the checkpoint was trained (its config's "
        "data.canonical_yaw), else false")
    threads: int | None = Field(None, ge=1, description="torch CPU threads (default: all)")
    seed: int = 0


class LearnedDescriptor(DescriptorExtractor[LearnedParams]):
    """Shared machinery of the torch descriptors; subclasses fix the architecture."""

    architecture: ClassVar[str] = ""
    features: ClassVar[tuple[str, ...]] = ()

    min_points: ClassVar[int] = 21
    _points: int
    _canonical: bool

    @property
    def dim(self) -> int:
        """Descriptor length."""
        return int(self.params.output_dim)

    def checkpoint_identity(self) -> dict[str, Any]:
        """The sha256 of the checkpoint loaded, or the seed of the untrained network."""
        weights = self.params.weights
        if weights == "auto":
            weights = self.architecture if self.architecture in shipped_weights() else None
        if weights is None:
            return {"trained": False, "seed": self.params.seed}
        path = resolve_weights(weights, self.architecture)
        return {"trained": True, "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}

    @classmethod
    def info(cls) -> dict[str, Any]:
        """Extra fields for ``seqlpd plugins --json``: the parameter count."""
        import torch

        from seqlpd.nn.checkpoint import build_model, count_parameters

        with torch.device("meta"):   # shapes only: no memory, no initialisation
            model = build_model(cls.architecture)
        return {"parameters": count_parameters(model)}

    @cached_property
    def model(self) -> nn.Module:
        """The network on its device, in eval mode (loaded on first use)."""
        import torch

        from seqlpd.nn.checkpoint import build_model, load_checkpoint

        p = self.params
        torch.set_num_threads(p.threads or os.cpu_count() or 1)
        weights = p.weights
        if weights == "auto":
            weights = self.architecture if self.architecture in shipped_weights() else None
            if weights is None:
                logger.warning("%s: no shipped weights; using an UNTRAINED network (seed %d). "
                               "Pass weights: PATH for a trained one", self.name, p.seed)
        trained_points, trained_canonical = None, False
        if weights is None:
            torch.manual_seed(p.seed)
            model = build_model(self.architecture, output_dim=p.output_dim)
        else:
            ck = load_checkpoint(resolve_weights(weights, self.architecture),
                                 architecture=self.architecture, output_dim=p.output_dim)
            model = ck.model()
            trained_points = ck.config.get("data", {}).get("num_points")
            trained_canonical = bool(ck.config.get("data", {}).get("canonical_yaw", False))
        # The network sees the density it was trained at unless the user says otherwise.
        self._points = int(p.num_points or trained_points or DEFAULT_POINTS)
        self._canonical = trained_canonical if p.canonical_yaw is None else p.canonical_yaw
        return model.to(self.device).eval()

    @property
    def input_points(self) -> int:
        """Points per cloud fed to the network (resolved when the model loads)."""
        _ = self.model
        return self._points

    @cached_property
    def device(self) -> str:
        """``cuda`` when asked or when ``auto`` finds a GPU, else ``cpu``."""
        import torch

        want = self.params.device
        if want == "cuda" and not torch.cuda.is_available():
            raise InputError(f"{self.name}: device 'cuda' asked but torch sees no GPU; "
                             f"use device: cpu or auto")
        return "cuda" if want == "cuda" or (want == "auto" and torch.cuda.is_available()) else "cpu"

    def prepare(self, cloud: np.ndarray, index: int = 0) -> np.ndarray:
        """One cloud as the network's ``(num_points, 3 + F)`` float32 input."""
        from seqlpd.data.submaps import scan_cloud

        p = self.params
        n = self.input_points
        pts = scan_cloud(cloud, n if p.resample else None, ground=p.remove_ground, seed=p.seed)
        if pts.shape[0] != n:
            raise InputError(f"{self.name}: cloud {index} has {pts.shape[0]} points, the "
                             f"network takes {n}; set resample: true or cut it first")
        return network_input(pts, self.features, canonical=self._canonical,
                             normalise_cloud=p.normalise)

    def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
        import torch

        bs = self.params.batch_size
        model = self.model
        out = []
        with torch.inference_mode():
            for s in range(0, len(clouds), bs):
                # NumPy's BLAS pool would fight torch's threads (seqlpd.descriptors.threads).
                with single_threaded_blas():
                    x = np.stack([self.prepare(c, s + i)
                                  for i, c in enumerate(clouds[s:s + bs])])
                out.append(model(torch.from_numpy(x).to(self.device)).float().cpu().numpy())
        return np.concatenate(out)


def network_input(points: np.ndarray, features: tuple[str, ...], *, canonical: bool,
                  normalise_cloud: bool = True) -> np.ndarray:
    """One cloud, already at the network's point count, as its ``(N, 3 + F)`` input: turned
    to its canonical heading if ``canonical``, normalised, local features appended.

    Training (:func:`seqlpd.training.trainer.network_inputs`) and :meth:`prepare` both call
    this, so a checkpoint sees at inference the input it was trained on.
    """
    from seqlpd.data.submaps import canonical_yaw, normalise

    pts = canonical_yaw(points) if canonical else points
    return with_features(normalise(pts) if normalise_cloud else pts, features)


def with_features(points: np.ndarray, features: tuple[str, ...]) -> np.ndarray:
    """``(N, 3)`` points with their local features appended, as float32."""
    from seqlpd.descriptors.local_features import local_features

    pts = np.asarray(points, dtype=np.float32)[:, :3]
    if not features:
        return np.ascontiguousarray(pts)
    return np.concatenate([pts, local_features(pts, features=features)], axis=1)


class PointNetVLADDescriptor(LearnedDescriptor):
    """PointNetVLAD (Uy and Lee 2018): PointNet + NetVLAD, 256-d, about 19.78 M parameters."""

    name = "pointnetvlad"
    architecture = "pointnetvlad"


class LPDLightDescriptor(LearnedDescriptor):
    """LPD-Light (SeqLPD): xyz + 4 local features, feature-space graph aggregation, NetVLAD."""

    name = "lpd_light"
    architecture = "lpd_light"
    features = ("dz", "vz", "s2d", "l2d")


class LPDNetDescriptor(LearnedDescriptor):
    """LPD-Net: xyz + 10 local features, feature- and Cartesian-space graph branches."""

    name = "lpd_net"
    architecture = "lpd_net"
    features = ("curvature_change", "omnivariance", "linearity", "eigen_entropy", "density",
                "verticality", "dz", "vz", "s2d", "l2d")
