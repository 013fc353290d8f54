"""Height rings for seqlpd: the worked example of a third-party descriptor plugin.

Installing this distribution is enough: seqlpd finds it through the ``seqlpd`` entry-point
group and registers ``height_rings`` as a descriptor.
"""

from seqlpd_heightrings.descriptor import HeightRings

__version__ = "0.1.0"

__all__ = ["HeightRings"]
