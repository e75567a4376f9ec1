"""`python -m pyroswarm` = the `pyroswarm` command."""

import sys

from pyroswarm.cli import main

sys.exit(main())
