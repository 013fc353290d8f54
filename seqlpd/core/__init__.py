"""Abstract interfaces of the component kinds, and the shared component base."""

from seqlpd.core.clusterer import Clusterer
from seqlpd.core.component import Component, Params
from seqlpd.core.dataset import Dataset
from seqlpd.core.descriptor import DescriptorExtractor
from seqlpd.core.matcher import Matcher
from seqlpd.core.verifier import Verification, Verifier

__all__ = [
    "Clusterer",
    "Component",
    "Dataset",
    "DescriptorExtractor",
    "Matcher",
    "Params",
    "Verification",
    "Verifier",
]
