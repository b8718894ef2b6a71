"""`python -m lfpid`: the `lfpid` command."""
import sys

from .cli import main

sys.exit(main())
