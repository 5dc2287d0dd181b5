"""The examples in the package's docstrings run and give what they show."""

import doctest

import rotbatch
import rotbatch._align
import rotbatch._files


def test_docstring_examples():
    for mod in (rotbatch, rotbatch._files, rotbatch._align):
        res = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE)
        assert res.failed == 0, f"{mod.__name__}: {res.failed} of {res.attempted} failed"
        assert res.attempted > 0
