"""The conformance kit: checks any seqlpd component, built-in or third-party, must pass.

Use it from a plugin's own tests::

    from seqlpd.testing import assert_conforms
    from my_plugin import MyDescriptor

    def test_conforms():
        assert_conforms(MyDescriptor)

or check everything that is registered with :func:`registered_components` and
:func:`check_registered`. ``seqlpd check-plugin NAME`` runs the same checks and prints a table.
"""

from seqlpd.testing.results import CheckResult, failures, format_results
from seqlpd.testing.runner import (
    assert_conforms,
    check_clusterer,
    check_component,
    check_dataset,
    check_descriptor,
    check_matcher,
    check_registered,
    check_verifier,
    registered_components,
)

__all__ = [
    "CheckResult",
    "assert_conforms",
    "check_clusterer",
    "check_component",
    "check_dataset",
    "check_descriptor",
    "check_matcher",
    "check_registered",
    "check_verifier",
    "failures",
    "format_results",
    "registered_components",
]
