"""``python -m seqlpd``: the ``seqlpd`` command, for a checkout on ``PYTHONPATH`` that is not
installed (a GPU machine that gets the working tree but cannot pip-install it)."""

from seqlpd.cli.main import main

main()
