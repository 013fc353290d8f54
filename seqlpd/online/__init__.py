"""Online loop-closure detection for SLAM systems: :class:`LoopDetector` and its map store."""

from seqlpd.config.schema import OnlineParams
from seqlpd.online.detector import LoopDetector
from seqlpd.online.params import DetectorStats, OnlineClosure
from seqlpd.online.snapshot import DetectorSnapshot

__all__ = ["DetectorSnapshot", "DetectorStats", "LoopDetector", "OnlineClosure", "OnlineParams"]
