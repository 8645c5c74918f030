"""``python -m foon_drake`` is the same as the ``foon-drake`` command."""

from foon_drake.cli import main

raise SystemExit(main())
