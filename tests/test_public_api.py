"""The public face (issue 18): ``import gyrodesign as gd`` is instant and imports nothing else;
every public name resolves to the function its table names, and every one carries a numpydoc
Examples section whose examples run (doctest) and give what they say."""

import doctest
import importlib
import subprocess
import sys

import pytest

import gyrodesign as gd


def test_importing_the_package_imports_nothing_else():
    code = ("import sys, time; t = time.perf_counter(); import gyrodesign; "
            "t = time.perf_counter() - t; "
            "print(sorted(m for m in sys.modules if m.startswith('gyrodesign.')), t)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, check=True).stdout.split()
    assert out[0] == "[]" and float(out[1]) < 0.3


def test_every_public_name_is_the_library_function_it_names():
    assert sorted(gd.__all__) == sorted(["__version__", *gd._API])
    for name, module in gd._API.items():
        assert getattr(gd, name) is getattr(importlib.import_module(module), name), name
    assert set(gd._API) <= set(dir(gd))
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        gd.nothing        # noqa: B018


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(gd._API))
def test_every_public_name_has_an_example_that_runs(name):
    obj = getattr(gd, name)
    assert "Examples\n    --------\n" in (obj.__doc__ or ""), f"{name}: no Examples section"
    tests = doctest.DocTestFinder(recurse=False).find(obj, name, globs={})
    assert tests and tests[0].examples, name
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for test in tests:
        runner.run(test)
    assert runner.failures == 0, f"{name}: {runner.failures} example(s) failed (see above)"


def test_the_package_docstring_example_runs():
    failures, tried = doctest.testmod(gd, optionflags=doctest.ELLIPSIS)
    assert tried > 0 and failures == 0


def test_the_command_line_says_its_version():
    out = subprocess.run([sys.executable, "-m", "gyrodesign", "--version"], capture_output=True,
                         text=True, timeout=60, check=True).stdout
    assert out.strip() == f"gyrodesign {gd.__version__}"
