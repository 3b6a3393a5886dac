"""``python -m jaxplan …``: the ``jaxplan`` command (`jaxplan.cli.main`)."""

from jaxplan.cli import main

main()
