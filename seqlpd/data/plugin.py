"""Default plugin registering the built-in dataset readers."""

from __future__ import annotations

from seqlpd.plugins.hookspecs import Register, hookimpl


@hookimpl
def register_datasets(register: Register) -> None:
    """Register the KITTI, scan-folder, PointNetVLAD-run, kiss-icp, descriptor-file and
    BEV-image readers."""
    from seqlpd.data.bev import BEVFolder
    from seqlpd.data.descriptor_file import DescriptorFile
    from seqlpd.data.folder import ScanFolder
    from seqlpd.data.kiss import KissDataset
    from seqlpd.data.kitti import KittiOdometry
    from seqlpd.data.pnv import PointNetVLADRun

    for cls in (KittiOdometry, ScanFolder, PointNetVLADRun, KissDataset, DescriptorFile,
                BEVFolder):
        register(cls)
