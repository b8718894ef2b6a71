"""``python -m lfpid.book``: the book pipeline (`lfpid.book.runner`)."""
import sys

from .runner import main

sys.exit(main())
