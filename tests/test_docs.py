"""The Examples sections of the public API run as written (numpydoc, as python-control does)."""
import doctest

import pytest

from lfpid import api, config, controller, gains, response, robots, seeds, settings


@pytest.mark.parametrize("module", [api, config, controller, gains, response, robots, seeds, settings],
                         ids=lambda m: m.__name__)
def test_docstring_examples_run(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
