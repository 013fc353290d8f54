"""Online loop-closure detection for SLAM systems: :class:`LoopDetector` and its map store."""

from seqlpd.online.detector import LoopDetector
from seqlpd.online.params import DetectorStats, OnlineClosure, OnlineParams

__all__ = ["DetectorStats", "LoopDetector", "OnlineClosure", "OnlineParams"]
