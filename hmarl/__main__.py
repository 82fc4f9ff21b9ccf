"""`python -m hmarl`: the `hmarl` command line."""

from hmarl.cli import main

raise SystemExit(main())
