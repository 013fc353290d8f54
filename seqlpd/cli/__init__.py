"""The ``seqlpd`` command line."""
