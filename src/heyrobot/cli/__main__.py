"""``python -m heyrobot.cli``."""

from heyrobot.cli import main

raise SystemExit(main())
