"""``python -m rbt_cli`` is the ``rbt`` command."""

from rbt_cli.entry import main

main()
