"""PyTorch modules of the learned descriptors (imports torch: load only when needed)."""

from seqlpd.nn.lpd_light import LPDLight
from seqlpd.nn.netvlad import ContextGating, NetVLAD
from seqlpd.nn.pointnetvlad import PointNetVLAD
from seqlpd.nn.tnet import TNet

__all__ = ["ContextGating", "LPDLight", "NetVLAD", "PointNetVLAD", "TNet"]
